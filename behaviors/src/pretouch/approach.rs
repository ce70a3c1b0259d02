//! The approach to a grasp: a pre-grasp pose backed off from the target grasp pose along the
//! approach axis, and the straight final segment from it to the target (000 §V-C: "the
//! robot … moves the hand to the approximate center of the object and executes a grasp
//! strategy using our controller"; the pre-touch controllers then take over).
//!
//! Poses are palm poses in the world. The approach axis is given in the target's own frame
//! (for a Barrett hand, the palm normal +z, the direction the fingers close around), so the
//! hand moves along it, at the target's orientation, over the final segment. Whether the
//! segment is clear is checked against a signed distance function of the obstacles (the
//! target object excluded), with the hand swept as a set of spheres, by sphere tracing:
//! each step advances by the current clearance, so no obstacle thinner than a step can be
//! jumped over.

use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};

/// Largest number of sphere-tracing steps along a segment, per sphere.
pub const MAX_TRACE_STEPS: usize = 100_000;

/// How to approach a target grasp pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachSpec {
    /// Distance from the pre-grasp pose to the target along the approach axis (m).
    pub standoff: f64,
    /// Direction of travel over the final segment, in the target's frame.
    pub approach_axis: Vector3<f64>,
}

impl Default for ApproachSpec {
    /// 10 cm along the palm normal (+z).
    fn default() -> Self {
        Self {
            standoff: 0.10,
            approach_axis: Vector3::z(),
        }
    }
}

/// Why an approach cannot be planned.
#[derive(Debug, Clone, PartialEq)]
pub enum ApproachError {
    /// The spec is unusable.
    BadSpec(String),
    /// The final segment hits an obstacle.
    Blocked {
        /// Fraction of the way from pre-grasp to target where the hand first touches.
        fraction: f64,
        /// Which of the hand's spheres.
        sphere: usize,
    },
}

impl std::fmt::Display for ApproachError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadSpec(m) => write!(f, "approach: {m}"),
            Self::Blocked { fraction, sphere } => write!(
                f,
                "approach: the straight final segment is blocked {:.0}% of the way in \
                 (hand sphere {sphere})",
                fraction * 100.0
            ),
        }
    }
}

impl std::error::Error for ApproachError {}

/// A sphere bounding part of the hand, in the palm frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSphere {
    /// Centre in the palm frame (m).
    pub centre: Point3<f64>,
    /// Radius (m).
    pub radius: f64,
}

/// The straight final segment: constant orientation, translation from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightSegment {
    /// The pre-grasp pose.
    pub start: Isometry3<f64>,
    /// The target grasp pose.
    pub end: Isometry3<f64>,
}

impl StraightSegment {
    /// Length of the segment (m).
    pub fn length(&self) -> f64 {
        (self.end.translation.vector - self.start.translation.vector).norm()
    }

    /// The pose a fraction `f` ∈ [0, 1] of the way (clamped), at the target's orientation.
    pub fn at(&self, f: f64) -> Isometry3<f64> {
        let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) };
        let a = self.start.translation.vector;
        let b = self.end.translation.vector;
        Isometry3::from_parts(Translation3::from(a + (b - a) * f), self.end.rotation)
    }

    /// Waypoints no more than `max_step` apart, both ends included.
    pub fn waypoints(&self, max_step: f64) -> impl Iterator<Item = Isometry3<f64>> + '_ {
        let n = if max_step.is_finite() && max_step > 0.0 {
            ((self.length() / max_step).ceil() as usize).clamp(1, MAX_TRACE_STEPS)
        } else {
            1
        };
        (0..=n).map(move |i| self.at(i as f64 / n as f64))
    }

    /// Check that every sphere of the hand stays clear of the obstacles described by
    /// `signed_distance` (metres from a point to the nearest obstacle surface, negative
    /// inside; must not overestimate) along the whole segment, with `margin` to spare.
    /// Returns the smallest clearance found.
    pub fn check_clear(
        &self,
        spheres: &[HandSphere],
        margin: f64,
        signed_distance: impl Fn(&Point3<f64>) -> f64,
    ) -> Result<f64, ApproachError> {
        let length = self.length();
        let margin = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        // Smallest step: below it the hand is treated as touching.
        let min_step = 1e-4;
        let mut smallest = f64::INFINITY;
        for (n, sphere) in spheres.iter().enumerate() {
            let mut travelled = 0.0;
            for _ in 0..MAX_TRACE_STEPS {
                let f = if length > 0.0 {
                    travelled / length
                } else {
                    1.0
                };
                let centre = self.at(f) * sphere.centre;
                let clearance = signed_distance(&centre) - sphere.radius;
                let clearance = if clearance.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    clearance
                };
                smallest = smallest.min(clearance);
                if clearance <= margin {
                    return Err(ApproachError::Blocked {
                        fraction: f,
                        sphere: n,
                    });
                }
                if travelled >= length {
                    break;
                }
                travelled = (travelled + (clearance - margin).max(min_step)).min(length);
            }
        }
        Ok(smallest)
    }
}

/// The pre-grasp pose: the target backed off by `standoff` against the approach axis,
/// at the target's orientation.
pub fn pregrasp_pose(
    target: &Isometry3<f64>,
    spec: &ApproachSpec,
) -> Result<Isometry3<f64>, ApproachError> {
    if !(spec.standoff.is_finite() && spec.standoff >= 0.0) {
        return Err(ApproachError::BadSpec(format!(
            "standoff must be a distance ≥ 0 m (got {})",
            spec.standoff
        )));
    }
    let axis = Unit::try_new(spec.approach_axis, 1e-9)
        .filter(|a| a.iter().all(|v| v.is_finite()))
        .ok_or_else(|| {
            ApproachError::BadSpec(format!(
                "approach axis must be a non-zero direction (got {:?})",
                spec.approach_axis.as_slice()
            ))
        })?;
    let world_axis = target.rotation * axis.into_inner();
    Ok(Isometry3::from_parts(
        Translation3::from(target.translation.vector - world_axis * spec.standoff),
        target.rotation,
    ))
}

/// Pre-grasp pose and straight final segment for `target`.
pub fn plan_approach(
    target: &Isometry3<f64>,
    spec: &ApproachSpec,
) -> Result<StraightSegment, ApproachError> {
    Ok(StraightSegment {
        start: pregrasp_pose(target, spec)?,
        end: *target,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn target() -> Isometry3<f64> {
        // Palm at (0.5, 0, 0.2) turned 90° about world x, so its +z points along world −y.
        Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.2),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        )
    }

    #[test]
    fn the_pregrasp_pose_backs_off_against_the_approach_axis() {
        let spec = ApproachSpec {
            standoff: 0.1,
            approach_axis: Vector3::z(),
        };
        let p = pregrasp_pose(&target(), &spec).unwrap();
        // The palm's +z is world −y, so backing off 10 cm puts the palm at y = +0.1.
        assert!((p.translation.vector - Vector3::new(0.5, 0.1, 0.2)).norm() < 1e-12);
        assert!(p.rotation.angle_to(&target().rotation) < 1e-12);
        // The axis need not be unit length: (0, 0, 5) is the same direction.
        let q = pregrasp_pose(
            &target(),
            &ApproachSpec {
                standoff: 0.1,
                approach_axis: Vector3::new(0.0, 0.0, 5.0),
            },
        )
        .unwrap();
        assert!((q.translation.vector - p.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn bad_specs_are_refused_with_a_reason() {
        let e = pregrasp_pose(
            &target(),
            &ApproachSpec {
                standoff: -0.1,
                approach_axis: Vector3::z(),
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("standoff"), "{e}");
        let e = pregrasp_pose(
            &target(),
            &ApproachSpec {
                standoff: 0.1,
                approach_axis: Vector3::zeros(),
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("approach axis"), "{e}");
        assert!(
            pregrasp_pose(
                &target(),
                &ApproachSpec {
                    standoff: 0.1,
                    approach_axis: Vector3::new(f64::NAN, 0.0, 1.0),
                },
            )
            .is_err()
        );
    }

    #[test]
    fn the_final_segment_is_straight_at_constant_orientation() {
        let seg = plan_approach(&target(), &ApproachSpec::default()).unwrap();
        assert!((seg.length() - 0.1).abs() < 1e-12);
        let pts: Vec<_> = seg.waypoints(0.03).collect();
        // 10 cm in steps of at most 3 cm: 4 steps, 5 waypoints.
        assert_eq!(pts.len(), 5);
        assert_eq!(pts[0], seg.start);
        assert!((pts[4].translation.vector - seg.end.translation.vector).norm() < 1e-12);
        for w in &pts {
            // On the line x = 0.5, z = 0.2 and at the target's orientation.
            let t = w.translation.vector;
            assert!((t.x - 0.5).abs() < 1e-12 && (t.z - 0.2).abs() < 1e-12);
            assert!(w.rotation.angle_to(&target().rotation) < 1e-12);
        }
        assert_eq!(seg.at(-1.0), seg.at(0.0));
    }

    #[test]
    fn a_clear_segment_reports_its_smallest_clearance() {
        let seg = plan_approach(&target(), &ApproachSpec::default()).unwrap();
        // A wall at world x = 0.6 (signed distance 0.6 − x); a palm sphere of 4 cm radius at
        // the palm origin: clearance 0.6 − 0.5 − 0.04 = 6 cm all the way.
        let sphere = HandSphere {
            centre: Point3::origin(),
            radius: 0.04,
        };
        let c = seg.check_clear(&[sphere], 0.005, |p| 0.6 - p.x).unwrap();
        assert!((c - 0.06).abs() < 1e-12, "{c}");
    }

    #[test]
    fn an_obstacle_across_the_segment_blocks_it_where_it_is() {
        let seg = plan_approach(&target(), &ApproachSpec::default()).unwrap();
        // A ball of 1 cm radius at (0.5, 0.05, 0.2), halfway along the segment (the palm
        // travels from y = 0.1 to y = 0). A 2 cm palm sphere touches it when its centre is 3 cm
        // away, at y = 0.08: 20 % of the way.
        let ball = Point3::new(0.5, 0.05, 0.2);
        let sphere = HandSphere {
            centre: Point3::origin(),
            radius: 0.02,
        };
        let e = seg
            .check_clear(&[sphere], 0.0, |p| (p - ball).norm() - 0.01)
            .unwrap_err();
        match e {
            ApproachError::Blocked { fraction, sphere } => {
                assert_eq!(sphere, 0);
                assert!((fraction - 0.2).abs() < 0.002, "{fraction}");
            }
            other => panic!("{other}"),
        }
        // A finger sphere offset 3 cm to the side along palm x (world x) misses a thin rod
        // that the palm sphere would hit: each sphere is traced on its own path.
        let rod = |p: &Point3<f64>| ((p.x - 0.5).powi(2) + (p.z - 0.2).powi(2)).sqrt() - 0.002;
        let finger = HandSphere {
            centre: Point3::new(0.03, 0.0, 0.0),
            radius: 0.01,
        };
        assert!(seg.check_clear(&[finger], 0.0, rod).is_ok());
        assert!(seg.check_clear(&[sphere], 0.0, rod).is_err());
    }
}
