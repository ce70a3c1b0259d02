//! The finger distance controller, the bottom level of the reactive grasp closure
//! controller (000 §V-A).
//!
//! "The finger distance controller moves just the fingers in an attempt to keep all fingers
//! at a given distance from the object surface while closing them around the initial grasp
//! pose. To avoid collisions even in the initial stages of grasping, the finger distance
//! controller starts out using just raw proximity sensor values normalized for the
//! estimated object reflectivity (expected peak value). When available, it switches to
//! using distance information from the belief estimation process … Steadily decreasing the
//! desired surface distance allows one to close the fingers such that they simultaneously
//! touch the object surface."
//!
//! Pieces:
//! - [`ParallelProfile`]: what raw, normalised readings mean as a distance before any belief
//!   exists — the forward model along d with the surface parallel to the pad, inverted. A
//!   reading is read as the distance at which a parallel surface would give it; the nearest
//!   of the three sensors counts (the conservative choice for not colliding).
//! - [`FingerDistanceController`]: picks the belief's distance once its spread is small,
//!   the raw apparent distance otherwise, and turns the gap error into a closing speed.
//! - [`GapSchedule`]: the steadily decreasing desired gap, shared by all fingers; it only
//!   moves on while every finger is within a tolerance of it, so a lagging finger holds the
//!   others back and they arrive together.

use super::calibration::{CONSTELLATION_SENSORS, Readings};
use super::lwlr::ForwardModel;
use super::surface_pose::SurfacePose;

/// Distances along d at which [`ParallelProfile::from_model`] samples the model.
pub const PROFILE_SAMPLES: usize = 200;

/// The forward model with the surface parallel to the pad, as a function of d, per sensor,
/// on the 1..100 scale.
#[derive(Debug, Clone, PartialEq)]
pub struct ParallelProfile {
    d: Vec<f64>,
    readings: Vec<Readings>,
}

impl ParallelProfile {
    /// Sample `model` at x_rot = z_rot = 0 over its calibrated distances.
    pub fn from_model(model: &ForwardModel) -> Self {
        let axis = model.calibration_grid().d;
        let d: Vec<f64> = (0..PROFILE_SAMPLES)
            .map(|n| axis.min + (axis.max - axis.min) * n as f64 / (PROFILE_SAMPLES - 1) as f64)
            .collect();
        let readings = d
            .iter()
            .map(|&d| model.predict(&SurfacePose::new(d, 0.0, 0.0)))
            .collect();
        Self { d, readings }
    }

    /// A profile from samples (increasing distances); `None` unless there are at least two,
    /// strictly increasing and finite.
    pub fn from_samples(d: Vec<f64>, readings: Vec<Readings>) -> Option<Self> {
        let ok = d.len() >= 2
            && d.len() == readings.len()
            && d.iter().all(|v| v.is_finite())
            && d.windows(2).all(|w| w[1] > w[0])
            && readings.iter().flatten().all(|v| v.is_finite());
        ok.then_some(Self { d, readings })
    }

    /// The largest distance the profile covers (m).
    pub fn range(&self) -> f64 {
        self.d[self.d.len() - 1]
    }

    /// The distance at which a parallel surface gives `reading` on `sensor`, searching from
    /// the far end (so a near-field rise, where the response is not monotone, is never
    /// chosen over the far-field branch). Readings brighter than the nearest sample give the
    /// nearest distance; dimmer than the farthest, `None` (nothing within range).
    pub fn apparent_distance(&self, sensor: usize, reading: f64) -> Option<f64> {
        if sensor >= CONSTELLATION_SENSORS || !reading.is_finite() {
            return None;
        }
        let n = self.d.len();
        let r = |i: usize| self.readings[i][sensor];
        if reading < r(n - 1) {
            return None;
        }
        for i in (0..n - 1).rev() {
            let (near, far) = (r(i), r(i + 1));
            if reading >= near.min(far) && reading <= near.max(far) {
                if near == far {
                    return Some(self.d[i]);
                }
                let f = (reading - near) / (far - near);
                return Some(self.d[i] + f * (self.d[i + 1] - self.d[i]));
            }
        }
        Some(self.d[0])
    }

    /// How near every sensor must come for its parallel reading to reach `reading`
    /// (normalised): the least of their apparent distances, infinite when even the
    /// calibration's far end reads brighter on all of them.
    pub fn seen_within(&self, reading: f64) -> f64 {
        (0..CONSTELLATION_SENSORS)
            .map(|s| self.apparent_distance(s, reading).unwrap_or(f64::INFINITY))
            .fold(f64::INFINITY, f64::min)
    }

    /// The nearest apparent distance over sensors 1–3 (`None` if none sees anything).
    pub fn nearest_apparent_distance(&self, normalised: &Readings) -> Option<f64> {
        (0..CONSTELLATION_SENSORS)
            .filter_map(|s| self.apparent_distance(s, normalised[s]))
            .reduce(f64::min)
    }
}

/// Where a finger's gap measurement came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapSource {
    /// Raw readings normalised by the reflectivity, through the parallel profile.
    Raw,
    /// The belief filter's expected distance, seen from the finger's current pose.
    Belief,
}

/// A finger's measured gap to the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapMeasurement {
    /// Gap along the pad normal (m).
    pub gap: f64,
    /// Where it came from.
    pub source: GapSource,
}

/// What one finger should do this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerCommand {
    /// Speed of the pad towards the surface along its normal (m/s); negative backs off.
    pub closing_speed: f64,
    /// Measured gap minus target gap (m), `None` when no surface is seen.
    pub error: Option<f64>,
    /// The measurement used, `None` when no surface is seen.
    pub source: Option<GapSource>,
}

/// The finger distance controller's gains (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerDistanceController {
    /// Closing speed per metre of gap error (1/s).
    pub gain: f64,
    /// Largest closing or backing-off speed (m/s).
    pub max_speed: f64,
    /// Closing speed while no sensor sees a surface (m/s) (searching inwards; the leaf
    /// fails when the finger reaches its range without seeing one).
    pub search_speed: f64,
    /// The belief's distance is used once its standard deviation in d is below this (m).
    pub belief_spread_limit: f64,
}

impl Default for FingerDistanceController {
    fn default() -> Self {
        Self {
            gain: 4.0,
            max_speed: 0.05,
            search_speed: 0.02,
            belief_spread_limit: 0.003,
        }
    }
}

impl FingerDistanceController {
    /// Whether a belief `(distance, spread)` is sharp enough to control on.
    pub fn confident(&self, (gap, spread): (f64, f64)) -> bool {
        gap.is_finite() && spread.is_finite() && spread < self.belief_spread_limit
    }

    /// The gap to use: the belief's (`belief` = (current distance, its spread)) when it is
    /// confident, the raw apparent distance otherwise, `None` when neither sees a surface.
    pub fn measure(
        &self,
        profile: &ParallelProfile,
        normalised: &Readings,
        belief: Option<(f64, f64)>,
    ) -> Option<GapMeasurement> {
        if let Some((gap, spread)) = belief
            && self.confident((gap, spread))
        {
            return Some(GapMeasurement {
                gap: gap.max(0.0),
                source: GapSource::Belief,
            });
        }
        profile
            .nearest_apparent_distance(normalised)
            .map(|gap| GapMeasurement {
                gap,
                source: GapSource::Raw,
            })
    }

    /// The command that drives the measured gap towards `target_gap`.
    pub fn command(&self, measured: Option<GapMeasurement>, target_gap: f64) -> FingerCommand {
        match measured {
            Some(m) => {
                let error = m.gap - target_gap;
                let v = if error.is_finite() {
                    (self.gain * error).clamp(-self.max_speed, self.max_speed)
                } else {
                    0.0
                };
                FingerCommand {
                    closing_speed: v,
                    error: Some(error),
                    source: Some(m.source),
                }
            }
            None => FingerCommand {
                closing_speed: self.search_speed.min(self.max_speed),
                error: None,
                source: None,
            },
        }
    }
}

/// Joint rate that moves the pad at `closing_speed` along its normal, given how fast the
/// pad moves along its normal per unit joint rate (`pad_speed_per_joint_rate`, m/rad,
/// positive when closing the joint moves the pad towards the surface). `None` when the joint
/// barely moves the pad along its normal (less than 1 mm per radian).
pub fn joint_rate(closing_speed: f64, pad_speed_per_joint_rate: f64) -> Option<f64> {
    (pad_speed_per_joint_rate.abs() >= 1e-3 && closing_speed.is_finite())
        .then(|| closing_speed / pad_speed_per_joint_rate)
}

/// The desired gap, steadily decreasing while the fingers keep up (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapSchedule {
    /// Gap to start from (m).
    pub initial: f64,
    /// Gap to end at (m) (0: touching; slightly negative to press).
    pub final_gap: f64,
    /// How fast the gap decreases (m/s).
    pub rate: f64,
    /// The gap moves on only while every finger is within this of it (m).
    pub sync_tolerance: f64,
    target: f64,
}

impl GapSchedule {
    /// A schedule, checked: finite values, `initial ≥ final_gap`, positive rate and tolerance.
    pub fn new(
        initial: f64,
        final_gap: f64,
        rate: f64,
        sync_tolerance: f64,
    ) -> Result<Self, String> {
        if ![initial, final_gap, rate, sync_tolerance]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err("gap schedule values must be finite".into());
        }
        if initial < final_gap {
            return Err(format!(
                "initial gap ({initial} m) is below the final gap ({final_gap} m)"
            ));
        }
        if rate <= 0.0 || sync_tolerance <= 0.0 {
            return Err("gap rate and sync tolerance must be positive".into());
        }
        Ok(Self {
            initial,
            final_gap,
            rate,
            sync_tolerance,
            target: initial,
        })
    }

    /// The current desired gap (m).
    pub fn target(&self) -> f64 {
        self.target
    }

    /// The schedule starting no farther out than `gap`: for an object the sensors only see
    /// from `gap`, a finger held at `initial` would hover where its readings sit at the
    /// detection floor, and the gap, waiting for it, would never move on. A `gap` at or inside
    /// the final gap (an object too dark to be seen before the fingers reach it) changes
    /// nothing: the close then goes by what the fingers find, not straight to its end.
    pub fn starting_within(mut self, gap: f64) -> Self {
        if gap.is_finite() && gap > self.final_gap {
            self.target = self.target.min(gap);
        }
        self
    }

    /// Whether the final gap has been reached.
    pub fn finished(&self) -> bool {
        self.target <= self.final_gap
    }

    /// Move the desired gap on by `rate · dt` if every finger's error (measured − target) is
    /// known and within the tolerance; hold it otherwise. Returns the new target.
    pub fn advance(&mut self, dt: f64, errors: &[Option<f64>]) -> f64 {
        let in_step = !errors.is_empty()
            && errors
                .iter()
                .all(|e| e.is_some_and(|e| e.abs() <= self.sync_tolerance));
        if in_step && dt.is_finite() && dt > 0.0 {
            self.target = (self.target - self.rate * dt).max(self.final_gap);
        }
        self.target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A profile reading 100 at the pad falling linearly to 10 at 30 mm, the same on all
    /// three sensors: the inverse is d = 30 mm · (100 − o) / 90.
    fn linear_profile() -> ParallelProfile {
        let d: Vec<f64> = (0..=30).map(|i| i as f64 * 0.001).collect();
        let r = d.iter().map(|d| [100.0 - 3000.0 * d; 3]).collect();
        ParallelProfile::from_samples(d, r).unwrap()
    }

    #[test]
    fn a_schedule_starts_within_what_the_sensors_see() {
        let s = GapSchedule::new(0.02, 0.0, 0.01, 0.002).unwrap();
        assert_eq!(s.starting_within(0.012).target(), 0.012);
        assert_eq!(s.starting_within(0.05).target(), 0.02);
        // Seen only at the final gap or not before contact: no start from it.
        assert_eq!(s.starting_within(0.0).target(), 0.02);
        assert_eq!(s.starting_within(-0.01).target(), 0.02);
        assert_eq!(s.starting_within(f64::NAN).target(), 0.02);
        assert!(!s.starting_within(0.0).finished());
    }

    #[test]
    fn the_parallel_profile_inverts_readings_to_distances() {
        let p = linear_profile();
        // o = 55 → d = 30 mm · 45/90 = 15 mm.
        assert!((p.apparent_distance(0, 55.0).unwrap() - 0.015).abs() < 1e-12);
        // Brighter than at the pad: touching.
        assert_eq!(p.apparent_distance(1, 140.0), Some(0.0));
        // Dimmer than at 30 mm: nothing in range.
        assert_eq!(p.apparent_distance(2, 5.0), None);
        assert_eq!(p.apparent_distance(3, 50.0), None);
        assert_eq!(p.apparent_distance(0, f64::NAN), None);
        // The nearest of three: readings 20, 55, 82 → 26.7, 15 and 6 mm.
        let d = p.nearest_apparent_distance(&[20.0, 55.0, 82.0]).unwrap();
        assert!((d - 0.006).abs() < 1e-12, "{d}");
        assert!((p.range() - 0.030).abs() < 1e-15);
        // Where every sensor reads 55 or more: within 15 mm; 5 is read beyond the far end.
        assert!((p.seen_within(55.0) - 0.015).abs() < 1e-12);
        assert_eq!(p.seen_within(5.0), f64::INFINITY);
    }

    #[test]
    fn a_near_field_rise_is_read_on_the_far_field_branch() {
        // Rises from 40 at the pad to 100 at 2 mm, then falls to 10 at 20 mm. A reading of 70
        // occurs on both branches (1 mm and 8.67 mm): the far one is chosen.
        let d = vec![0.0, 0.002, 0.02];
        let r = vec![[40.0; 3], [100.0; 3], [10.0; 3]];
        let p = ParallelProfile::from_samples(d, r).unwrap();
        // Far branch: 0.002 + (100 − 70)/(100 − 10) · 0.018 = 0.008.
        assert!((p.apparent_distance(0, 70.0).unwrap() - 0.008).abs() < 1e-12);
        assert!(ParallelProfile::from_samples(vec![0.0], vec![[1.0; 3]]).is_none());
        assert!(ParallelProfile::from_samples(vec![0.0, 0.0], vec![[1.0; 3], [2.0; 3]]).is_none());
    }

    #[test]
    fn raw_readings_are_used_until_the_belief_is_confident() {
        let c = FingerDistanceController::default();
        let p = linear_profile();
        let o = [55.0; 3]; // 15 mm raw
        let raw = c.measure(&p, &o, None).unwrap();
        assert_eq!(raw.source, GapSource::Raw);
        assert!((raw.gap - 0.015).abs() < 1e-12);
        // A belief with 5 mm spread is not trusted yet (limit 3 mm) …
        let m = c.measure(&p, &o, Some((0.012, 0.005))).unwrap();
        assert_eq!(m.source, GapSource::Raw);
        // … one with 1 mm is.
        let m = c.measure(&p, &o, Some((0.012, 0.001))).unwrap();
        assert_eq!(
            m,
            GapMeasurement {
                gap: 0.012,
                source: GapSource::Belief
            }
        );
        // Nothing seen and no belief: no measurement.
        assert_eq!(c.measure(&p, &[1.0; 3], None), None);
        assert_eq!(c.measure(&p, &[1.0; 3], Some((f64::NAN, 0.0))), None);
    }

    #[test]
    fn the_command_is_proportional_to_the_gap_error_and_saturates() {
        let c = FingerDistanceController {
            gain: 4.0,
            max_speed: 0.05,
            search_speed: 0.02,
            belief_spread_limit: 0.003,
        };
        let m = |gap| {
            Some(GapMeasurement {
                gap,
                source: GapSource::Raw,
            })
        };
        // 5 mm too far: close at 4/s · 5 mm = 20 mm/s.
        let cmd = c.command(m(0.015), 0.010);
        assert!((cmd.closing_speed - 0.02).abs() < 1e-12);
        assert!((cmd.error.unwrap() - 0.005).abs() < 1e-12);
        // 2 mm too near: back off at 8 mm/s.
        assert!((c.command(m(0.008), 0.010).closing_speed + 0.008).abs() < 1e-12);
        // 30 mm too far: saturated at 50 mm/s.
        assert_eq!(c.command(m(0.04), 0.010).closing_speed, 0.05);
        // Nothing seen: search inwards.
        let s = c.command(None, 0.010);
        assert_eq!((s.closing_speed, s.error, s.source), (0.02, None, None));
    }

    #[test]
    fn joint_rate_divides_by_the_pad_lever() {
        // 20 mm/s at a pad 80 mm from the joint moving straight along its normal: 0.25 rad/s.
        assert!((joint_rate(0.02, 0.08).unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(joint_rate(0.02, 0.0), None);
    }

    #[test]
    fn the_gap_decreases_only_while_all_fingers_keep_up() {
        let mut g = GapSchedule::new(0.02, 0.0, 0.01, 0.002).unwrap();
        // All within 2 mm: 10 mm/s · 0.1 s = 1 mm closer.
        let t = g.advance(0.1, &[Some(0.001), Some(-0.0015), Some(0.0)]);
        assert!((t - 0.019).abs() < 1e-12);
        // One finger 5 mm behind: hold.
        assert!((g.advance(0.1, &[Some(0.005), Some(0.0), Some(0.0)]) - 0.019).abs() < 1e-12);
        // One finger sees nothing: hold.
        assert!((g.advance(0.1, &[None, Some(0.0), Some(0.0)]) - 0.019).abs() < 1e-12);
        assert!(!g.finished());
        // Keeps going down to the final gap, never past it.
        for _ in 0..100 {
            g.advance(0.1, &[Some(0.0); 3]);
        }
        assert_eq!(g.target(), 0.0);
        assert!(g.finished());
        assert!(GapSchedule::new(0.0, 0.01, 0.01, 0.001).is_err());
        assert!(GapSchedule::new(0.02, 0.0, 0.0, 0.001).is_err());
        assert!(GapSchedule::new(f64::NAN, 0.0, 0.01, 0.001).is_err());
    }

    #[test]
    fn fingers_at_different_distances_touch_together() {
        // Three fingers start 30, 20 and 12 mm from the surface and follow the controller
        // and the shared schedule (pads move exactly as commanded). They should reach the
        // surface within one control period of each other.
        let c = FingerDistanceController::default();
        let mut g = GapSchedule::new(0.01, 0.0, 0.005, 0.001).unwrap();
        let mut gaps = [0.030, 0.020, 0.012];
        let dt = 0.01;
        let mut touched = [None; 3];
        for step in 0..5000 {
            let mut errors = [None; 3];
            for f in 0..3 {
                let cmd = c.command(
                    Some(GapMeasurement {
                        gap: gaps[f],
                        source: GapSource::Belief,
                    }),
                    g.target(),
                );
                gaps[f] -= cmd.closing_speed * dt;
                errors[f] = cmd.error;
                if touched[f].is_none() && gaps[f] <= 2e-4 {
                    touched[f] = Some(step);
                }
            }
            g.advance(dt, &errors);
            if touched.iter().all(|t| t.is_some()) {
                break;
            }
        }
        let t: Vec<usize> = touched
            .iter()
            .map(|t| t.expect("every finger touches"))
            .collect();
        let spread = t.iter().max().unwrap() - t.iter().min().unwrap();
        assert!(spread <= 1, "touch steps {t:?}");
    }
}
