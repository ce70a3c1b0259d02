//! Wrist force/torque sensor between the flange and the hand (003: ATI Gamma SI-65-5,
//! Fx,Fy 65 N, Fz 200 N, Tx..Tz 5 N·m). It reads the wrench the hand exerts on the sensor:
//! the hand's own weight and inertia, the held object's weight and inertia, the pull of a
//! receiver transmitted through the grasp, pushes on the hand, and finger contacts with the
//! table — all computed by the world from its physical state, expressed in the sensor frame
//! (z along the approach direction, as the palm frame), with bias, noise and saturation, and
//! a force zero that drifts (a random walk) and moves as the sensor warms up after power-on,
//! so a leaf must tare shortly before it compares forces.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;

use super::noise::gaussian;

/// Gamma SI-65-5 force resolution [N] used as default noise [recall: ATI data sheet 1/80 N].
pub const GAMMA_FORCE_NOISE: f64 = 0.0125;
/// Gamma SI-65-5 torque resolution [N·m] [recall: 1/1333 N·m].
pub const GAMMA_TORQUE_NOISE: f64 = 0.00075;
/// Sensing range in x, y [N] (003).
pub const GAMMA_FXY_RANGE: f64 = 65.0;
/// Sensing range in z [N] (003).
pub const GAMMA_FZ_RANGE: f64 = 200.0;
/// Torque range [N·m] (003).
pub const GAMMA_T_RANGE: f64 = 5.0;

/// Random-walk drift of the force zero [N/√s]: after a minute, σ ≈ 0.04 N, three times the
/// resolution. [assumption: no data-sheet figure in our references; the order of a
/// strain-gauge sensor's creep]
pub const DEFAULT_FORCE_DRIFT: f64 = 0.005;
/// Zero offset once warmed up (fx, fy, fz) [N] [assumption, as above: Fz, along the
/// sensor's long axis, moves most].
pub const DEFAULT_THERMAL_OFFSET: (f64, f64, f64) = (0.05, 0.05, 0.3);
/// Warm-up time constant [s] [assumption: minutes, as for any powered strain-gauge bridge].
pub const DEFAULT_WARM_UP_S: f64 = 300.0;

/// The force zero's warm-up offset `offset · (1 − e^(−t / τ))` at `t` seconds after
/// power-on (τ = `warm_up_s`; 0 or less: fully warm).
pub fn warm_up_offset(offset: &Vector3<f64>, warm_up_s: f64, t: f64) -> Vector3<f64> {
    if warm_up_s <= 0.0 {
        return *offset;
    }
    offset * (1.0 - (-t.max(0.0) / warm_up_s).exp())
}

/// One step `dt` of the force zero's random walk, σ = `rate` [N/√s] per axis (no draws at
/// rate 0).
pub fn drift_step<R: Rng + ?Sized>(drift: &mut Vector3<f64>, rate: f64, dt: f64, rng: &mut R) {
    if rate <= 0.0 || dt <= 0.0 {
        return;
    }
    let sigma = rate * dt.sqrt();
    for i in 0..3 {
        drift[i] += gaussian(rng, sigma);
    }
}

/// A wrench: force [N] and torque [N·m].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Wrench {
    /// Force.
    pub force: Vector3<f64>,
    /// Torque.
    pub torque: Vector3<f64>,
}

/// Accumulates forces applied to the hand at points, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WrenchAccumulator {
    /// Sum of forces [N].
    pub force: Vector3<f64>,
    /// Sum of torques about the world origin [N·m].
    pub torque_origin: Vector3<f64>,
}

impl WrenchAccumulator {
    /// Add a force `f` applied at world point `p`.
    pub fn add(&mut self, f: Vector3<f64>, p: &Point3<f64>) {
        self.force += f;
        self.torque_origin += p.coords.cross(&f);
    }

    /// The wrench in the sensor frame about the sensor origin.
    pub fn in_frame(&self, sensor: &Isometry3<f64>) -> Wrench {
        let o = sensor.translation.vector;
        let torque = self.torque_origin - o.cross(&self.force);
        let inv = sensor.rotation.inverse();
        Wrench {
            force: inv * self.force,
            torque: inv * torque,
        }
    }
}

/// Apply bias, noise and the Gamma's saturation to a true wrench.
pub fn measure<R: Rng + ?Sized>(
    truth: &Wrench,
    bias: &Vector3<f64>,
    force_noise: f64,
    torque_noise: f64,
    rng: &mut R,
) -> Wrench {
    let mut f = truth.force + bias;
    let mut t = truth.torque;
    for i in 0..3 {
        f[i] += gaussian(rng, force_noise);
        t[i] += gaussian(rng, torque_noise);
    }
    f.x = f.x.clamp(-GAMMA_FXY_RANGE, GAMMA_FXY_RANGE);
    f.y = f.y.clamp(-GAMMA_FXY_RANGE, GAMMA_FXY_RANGE);
    f.z = f.z.clamp(-GAMMA_FZ_RANGE, GAMMA_FZ_RANGE);
    t.iter_mut()
        .for_each(|v| *v = v.clamp(-GAMMA_T_RANGE, GAMMA_T_RANGE));
    Wrench {
        force: f,
        torque: t,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use rand::SeedableRng;

    #[test]
    fn the_zero_warms_up_to_its_offset_and_drifts_as_a_random_walk() {
        let offset = Vector3::new(0.0, 0.0, 0.3);
        assert_eq!(warm_up_offset(&offset, 300.0, 0.0), Vector3::zeros());
        let after_tau = warm_up_offset(&offset, 300.0, 300.0).z;
        assert!((after_tau - 0.3 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        assert!((warm_up_offset(&offset, 300.0, 1e5).z - 0.3).abs() < 1e-9);
        // 400 walks of 60 s in 10 ms steps: the spread after a minute is rate · √60.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let ends: Vec<f64> = (0..400)
            .map(|_| {
                let mut d = Vector3::zeros();
                for _ in 0..6_000 {
                    drift_step(&mut d, 0.005, 0.01, &mut rng);
                }
                d.z
            })
            .collect();
        let sd = (ends.iter().map(|x| x * x).sum::<f64>() / ends.len() as f64).sqrt();
        let expected = 0.005 * 60f64.sqrt();
        assert!((sd / expected - 1.0).abs() < 0.1, "σ {sd} vs {expected}");
        let mut still = Vector3::zeros();
        drift_step(&mut still, 0.0, 0.002, &mut rng);
        assert_eq!(still, Vector3::zeros());
    }

    #[test]
    fn a_hanging_load_reads_its_weight_along_gravity_in_the_sensor_frame() {
        // Sensor pointing down (approach z = −world z): a 0.5 kg load below it reads +z.
        let sensor = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let mut acc = WrenchAccumulator::default();
        acc.add(
            Vector3::new(0.0, 0.0, -0.5 * 9.81),
            &Point3::new(0.3, 0.0, 0.9),
        );
        let w = acc.in_frame(&sensor);
        assert!((w.force - Vector3::new(0.0, 0.0, 0.5 * 9.81)).norm() < 1e-9);
        assert!(w.torque.norm() < 1e-9, "load on the axis: no torque");
        // Off-axis by 0.1 m in world x: torque magnitude m g · 0.1.
        let mut acc = WrenchAccumulator::default();
        acc.add(
            Vector3::new(0.0, 0.0, -0.5 * 9.81),
            &Point3::new(0.4, 0.0, 0.9),
        );
        assert!((acc.in_frame(&sensor).torque.norm() - 0.5 * 9.81 * 0.1).abs() < 1e-9);
    }

    #[test]
    fn measurement_saturates_at_the_gamma_ranges() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let w = Wrench {
            force: Vector3::new(100.0, 0.0, -500.0),
            torque: Vector3::new(0.0, 9.0, 0.0),
        };
        let m = measure(&w, &Vector3::zeros(), 0.0, 0.0, &mut rng);
        assert_eq!(m.force.x, GAMMA_FXY_RANGE);
        assert_eq!(m.force.z, -GAMMA_FZ_RANGE);
        assert_eq!(m.torque.y, GAMMA_T_RANGE);
    }
}
