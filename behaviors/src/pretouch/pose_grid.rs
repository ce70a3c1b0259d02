//! Uniform grids over the surface-pose space s = (d, x_rot, z_rot).
//!
//! 000 §IV-E: "The states S are discretized to a uniform grid." The same grid type describes
//! the calibration set (the known surface poses a rig visits, 000 §III-A), the precomputed
//! forward-model table (`lwlr`) and the belief filter's state space (`belief`). Units are SI
//! throughout: d in metres, angles in radians.

use serde::{Deserialize, Serialize};

use super::surface_pose::SurfacePose;

/// One uniformly sampled axis: `count` values from `min` to `max` inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values (at least 2).
    pub count: usize,
}

impl Axis {
    /// An axis, checked: finite, `max > min`, `count ≥ 2`.
    pub fn new(min: f64, max: f64, count: usize) -> Result<Self, String> {
        let a = Self { min, max, count };
        a.validate()?;
        Ok(a)
    }

    /// Why this axis is unusable, if it is.
    pub fn validate(&self) -> Result<(), String> {
        if !self.min.is_finite() || !self.max.is_finite() {
            return Err(format!(
                "bounds must be finite (min {}, max {})",
                self.min, self.max
            ));
        }
        if self.max <= self.min {
            return Err(format!(
                "max ({}) must be greater than min ({})",
                self.max, self.min
            ));
        }
        if self.count < 2 {
            return Err(format!("count must be at least 2 (got {})", self.count));
        }
        if self.count > MAX_AXIS_COUNT {
            return Err(format!(
                "count must be at most {MAX_AXIS_COUNT} (got {})",
                self.count
            ));
        }
        Ok(())
    }

    /// Spacing between neighbouring values.
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.count - 1) as f64
    }

    /// The `i`-th value.
    pub fn value(&self, i: usize) -> f64 {
        self.min + self.step() * i as f64
    }

    /// Position of `v` in grid units (0 at `min`, `count − 1` at `max`), not clamped.
    pub fn coordinate(&self, v: f64) -> f64 {
        (v - self.min) / self.step()
    }

    /// The cell holding `v` and the fraction of the way to its upper node, with `v` clamped
    /// to the axis (constant extrapolation outside it).
    pub fn locate(&self, v: f64) -> (usize, f64) {
        let last = (self.count - 1) as f64;
        let u = self.coordinate(v);
        let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, last) };
        let i = (u.floor() as usize).min(self.count - 2);
        (i, u - i as f64)
    }

    /// Whether `v` lies within `[min, max]`.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// Largest number of values on one axis; keeps a hostile calibration file from asking for
/// an absurd allocation.
pub const MAX_AXIS_COUNT: usize = 4096;

/// Largest number of grid nodes (product of the three counts).
pub const MAX_GRID_NODES: usize = 4_000_000;

/// A uniform grid over (d, x_rot, z_rot). Nodes are numbered with d varying fastest:
/// `index = (j · z_rot.count + k) · d.count + i` for node (d_i, x_rot_j, z_rot_k), so that
/// one (x_rot, z_rot) orientation's distance profile is contiguous.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseGrid {
    /// Distance from the pad along its normal (m).
    pub d: Axis,
    /// Surface rotation about the pad's x axis (pitch) (rad).
    pub x_rot: Axis,
    /// Surface rotation about the pad's z axis (roll) (rad).
    pub z_rot: Axis,
}

impl PoseGrid {
    /// A grid, checked.
    pub fn new(d: Axis, x_rot: Axis, z_rot: Axis) -> Result<Self, String> {
        let g = Self { d, x_rot, z_rot };
        g.validate()?;
        Ok(g)
    }

    /// Why this grid is unusable, if it is.
    pub fn validate(&self) -> Result<(), String> {
        self.d.validate().map_err(|e| format!("d axis: {e}"))?;
        self.x_rot
            .validate()
            .map_err(|e| format!("x_rot axis: {e}"))?;
        self.z_rot
            .validate()
            .map_err(|e| format!("z_rot axis: {e}"))?;
        let n = self
            .d
            .count
            .checked_mul(self.x_rot.count)
            .and_then(|n| n.checked_mul(self.z_rot.count));
        match n {
            Some(n) if n <= MAX_GRID_NODES => Ok(()),
            _ => Err(format!(
                "{} × {} × {} nodes is more than {MAX_GRID_NODES}",
                self.d.count, self.x_rot.count, self.z_rot.count
            )),
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.d.count * self.x_rot.count * self.z_rot.count
    }

    /// Always false for a validated grid (kept for clippy's `len_without_is_empty`).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of node (i, j, k) = (d, x_rot, z_rot).
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (j * self.z_rot.count + k) * self.d.count + i
    }

    /// Node indices (i, j, k) of a flat index.
    pub fn node(&self, index: usize) -> (usize, usize, usize) {
        let i = index % self.d.count;
        let jk = index / self.d.count;
        (i, jk / self.z_rot.count, jk % self.z_rot.count)
    }

    /// The surface pose at node (i, j, k).
    pub fn pose(&self, i: usize, j: usize, k: usize) -> SurfacePose {
        SurfacePose {
            d: self.d.value(i),
            x_rot: self.x_rot.value(j),
            z_rot: self.z_rot.value(k),
        }
    }

    /// The surface pose at a flat index.
    pub fn pose_at(&self, index: usize) -> SurfacePose {
        let (i, j, k) = self.node(index);
        self.pose(i, j, k)
    }

    /// The pose in grid units (each axis divided by its step): the metric in which the
    /// forward model looks for nearest calibration points.
    pub fn coordinates(&self, s: &SurfacePose) -> [f64; 3] {
        [
            self.d.coordinate(s.d),
            self.x_rot.coordinate(s.x_rot),
            self.z_rot.coordinate(s.z_rot),
        ]
    }

    /// The grid this crate's belief filter uses by default: 20 distances from 0 to 38 mm
    /// (2 mm apart) and 31 × 31 orientations from −75° to 75° (5° apart).
    ///
    /// 000 §III-A calibrates d over 0.5–3.4 cm; we start at the pad (d = 0, touching) because
    /// the finger distance controller drives the gap to zero. 000's angular ranges
    /// (x_rot −30..110°, z_rot −40..140°) are where their curled fingers met the calibration
    /// card; beyond ±75° a Lambertian surface returns almost nothing (cos 75° ≈ 0.26, further
    /// attenuated by distance), so we keep the grid symmetric and there.
    pub fn default_belief() -> Self {
        let a = 75f64.to_radians();
        Self {
            d: Axis {
                min: 0.0,
                max: 0.038,
                count: 20,
            },
            x_rot: Axis {
                min: -a,
                max: a,
                count: 31,
            },
            z_rot: Axis {
                min: -a,
                max: a,
                count: 31,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_and_location() {
        let a = Axis::new(0.0, 0.038, 20).unwrap();
        assert!((a.step() - 0.002).abs() < 1e-15);
        assert!((a.value(19) - 0.038).abs() < 1e-15);
        let (i, f) = a.locate(0.005);
        assert_eq!(i, 2);
        assert!((f - 0.5).abs() < 1e-9);
        // Clamped at both ends, including the last node, which lies in the last cell.
        assert_eq!(a.locate(-1.0), (0, 0.0));
        let (i, f) = a.locate(1.0);
        assert_eq!(i, 18);
        assert!((f - 1.0).abs() < 1e-12);
        assert_eq!(a.locate(f64::NAN), (0, 0.0));
    }

    #[test]
    fn bad_axes_are_refused_with_a_reason() {
        assert!(Axis::new(1.0, 1.0, 3).unwrap_err().contains("greater"));
        assert!(Axis::new(0.0, 1.0, 1).unwrap_err().contains("at least 2"));
        assert!(Axis::new(f64::NAN, 1.0, 3).unwrap_err().contains("finite"));
        let big = Axis {
            min: 0.0,
            max: 1.0,
            count: 4000,
        };
        assert!(
            PoseGrid::new(big, big, big)
                .unwrap_err()
                .contains("more than")
        );
    }

    #[test]
    fn flat_indices_round_trip_with_distance_fastest() {
        let g = PoseGrid::default_belief();
        assert_eq!(g.len(), 20 * 31 * 31);
        assert_eq!(g.index(1, 0, 0), 1);
        assert_eq!(g.index(0, 0, 1), 20);
        assert_eq!(g.index(0, 1, 0), 20 * 31);
        for idx in [0, 1, 19, 20, 619, 620, 19219] {
            let (i, j, k) = g.node(idx);
            assert_eq!(g.index(i, j, k), idx);
        }
        let s = g.pose_at(g.index(0, 15, 15));
        assert!(s.x_rot.abs() < 1e-12 && s.z_rot.abs() < 1e-12 && s.d == 0.0);
    }
}
