//! Wrist force/torque sensor between the flange and the hand (003: ATI Gamma SI-65-5,
//! Fx,Fy 65 N, Fz 200 N, Tx..Tz 5 N·m). It reads the wrench the hand exerts on the sensor:
//! the hand's own weight and inertia, the held object's weight and inertia, the pull of a
//! receiver transmitted through the grasp, pushes on the hand, and finger contacts with the
//! table — all computed by the world from its physical state, expressed in the sensor frame
//! (z along the approach direction, as the palm frame), with bias, noise and saturation.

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
