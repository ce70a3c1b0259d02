//! 002 §5.3.1's gain calibration on the simulated T42, and a check of the kinematics
//! estimator it calibrates.
//!
//! Calibration, as 002 did it: an empty grasp and a grasp of a rigid 70 mm cylinder, each
//! an open-loop close (270° over 3.25 s, logged at 100 Hz). Ten frames of each give the
//! joint angles (002 read them off markers in overhead video; here the simulator's joint
//! angles stand for the video, the only ground truth this experiment uses), the actuator
//! positions and cells come from the hand's own sensors. G_P and G_D1 are the slopes over
//! the empty grasp's frames, G_D2 over the cylinder grasp's frames in which the estimator's
//! own force test puts the finger in mode 2 (proximal link stopped).
//!
//! Check: the estimator with the fitted gains on grasps nobody fitted on — cylinders and
//! boxes of 50, 70 and 90 mm (002's model set 1), each placed and turned (±45°) by a seed
//! from 1000 up — its joint angles at the grasp instant against the simulator's, and the
//! grasp polygon's aperture against the object's width across the fingers.
//!
//! The objects stand still: the hand-level simulation here does not push them, so 002's
//! "case 1" (a finger pushing an offset object to the centre) is not reproduced.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tendon_behaviors::classify::kinematics::{
    Gains, JointObservation, Mode, estimate_joints, fit_gains,
};
use tendon_behaviors::classify::parametric::{ParametricConfig, estimate};
use tendon_behaviors::hands::t42 as layout;
use tendon_sim::objects::ShapeSpec;

use super::mean_interval;
use super::t42_rig::{CLOSE_END, Grasp, Placement, grasp};

/// 002's gains (left, right): G_P, G_D1, G_D2 (units unpublished).
pub const PAPER: [Gains; 2] = [
    Gains {
        proximal: 3.58,
        distal_free: 0.26,
        distal_wrap: 5.29,
    },
    Gains {
        proximal: 3.38,
        distal_free: 0.11,
        distal_wrap: 5.06,
    },
];
/// Frames per calibration grasp (002: ten video frames).
const FRAMES: usize = 10;
/// Stiffness of the rigid (ABS) objects (N/m; the model-set-1 cylinders' in
/// trees/worlds/model-sets-002.ron).
const RIGID: f64 = 97_286.0;

/// 002's calibration object, a rigid 70 mm cylinder, placed 1 mm from the palm so that the
/// proximal links meet it on their cells (a contact the cells do not see cannot switch the
/// estimator's mode).
pub const CALIBRATION_CYLINDER: Placement = Placement {
    shape: ShapeSpec::Cylinder {
        diameter: 0.07,
        height: 0.1,
    },
    stiffness: RIGID,
    gap: 0.001,
    offset: 0.0,
    yaw: 0.0,
};

/// `FRAMES` evenly spaced picks of `samples`.
fn frames(samples: &[usize]) -> Vec<usize> {
    if samples.len() <= FRAMES {
        return samples.to_vec();
    }
    (0..FRAMES)
        .map(|k| samples[k * (samples.len() - 1) / (FRAMES - 1)])
        .collect()
}

fn observations(g: &Grasp, finger: usize, samples: &[usize]) -> Vec<JointObservation> {
    frames(samples)
        .into_iter()
        .map(|t| JointObservation {
            actuator: g.record.actual(t)[finger],
            proximal: g.joints[t][finger][0],
            distal: g.joints[t][finger][1],
        })
        .collect()
}

/// One finger's fitted gains beside 002's.
#[derive(Debug, Clone, Serialize)]
pub struct FittedFinger {
    pub finger: &'static str,
    pub gains: Gains,
    pub paper: Gains,
    /// Frames of the cylinder grasp in mode 2 the G_D2 fit used.
    pub wrap_frames: usize,
}

/// The estimator's errors on one check grasp.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub seed: u64,
    pub placement: Placement,
    /// |estimated − simulated| at the grasp instant, both fingers' proximal and distal
    /// joints (degrees).
    pub joint_error_deg: Vec<f64>,
    /// Aperture − width (mm); `None` when the cells of only one finger touched.
    pub aperture_error_mm: Option<f64>,
}

/// The experiment's results.
#[derive(Debug, Clone, Serialize)]
pub struct GainsReport {
    pub fingers: Vec<FittedFinger>,
    pub checks: Vec<Check>,
}

/// Fits the gains, then checks the estimator on `seeds`.
pub fn run(seeds: std::ops::Range<u64>) -> Result<GainsReport, String> {
    let empty = grasp(None, 1);
    let wrap = grasp(Some(&CALIBRATION_CYLINDER), 2);
    let any = Gains {
        proximal: 1.0,
        distal_free: 0.0,
        distal_wrap: 1.0,
    };
    let modes = estimate_joints(&wrap.record, &layout::layout(any, any), &layout::THRESHOLDS);
    let closing: Vec<usize> = (0..=CLOSE_END).collect();
    let mut fitted = Vec::new();
    for (f, name) in ["left", "right"].into_iter().enumerate() {
        let wrapping: Vec<usize> = closing
            .iter()
            .copied()
            .filter(|&t| modes.at(t)[f].mode == Mode::ProximalContact)
            .collect();
        let g = fit_gains(
            &observations(&empty, f, &closing),
            &observations(&wrap, f, &wrapping),
        )
        .ok_or_else(|| {
            format!("the {name} finger's calibration grasps gave too few frames to fit")
        })?;
        fitted.push(FittedFinger {
            finger: name,
            gains: g,
            paper: PAPER[f],
            wrap_frames: frames(&wrapping).len(),
        });
    }
    let hand = layout::layout(fitted[0].gains, fitted[1].gains);
    let config = ParametricConfig::new(layout::THRESHOLDS);
    let mut checks = Vec::new();
    for seed in seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cylinder = rng.random_bool(0.5);
        let size = [0.05, 0.07, 0.09][rng.random_range(0..3)];
        let shape = if cylinder {
            ShapeSpec::Cylinder {
                diameter: size,
                height: 0.1,
            }
        } else {
            ShapeSpec::Box {
                size: (size, size, 0.1),
            }
        };
        let placement = Placement {
            shape,
            stiffness: RIGID,
            gap: rng.random_range(0.001..0.02),
            offset: rng.random_range(-0.005..0.005),
            yaw: if cylinder {
                0.0
            } else {
                rng.random_range(-0.785..0.785)
            },
        };
        let g = grasp(Some(&placement), seed);
        let width = placement.width();
        let Some(e) = estimate(&g.record, &hand, &config) else {
            continue;
        };
        let truth = g.joints[e.grasp_instant];
        let joint_error_deg = (0..2)
            .flat_map(|f| {
                [
                    (e.joints[f].proximal - truth[f][0]).abs(),
                    (e.joints[f].distal - truth[f][1]).abs(),
                ]
            })
            .map(f64::to_degrees)
            .collect();
        checks.push(Check {
            seed,
            placement,
            joint_error_deg,
            aperture_error_mm: e.aperture.map(|a| (a - width) * 1000.0),
        });
    }
    Ok(GainsReport {
        fingers: fitted,
        checks,
    })
}

/// Prints the fit beside 002's and the check's errors with their 95% intervals.
pub fn print(r: &GainsReport) {
    println!(
        "002 §5.3.1 estimator gains, fitted on the simulated T42 (joint rad per actuator rad)"
    );
    println!(
        "{:<6} {:>7} {:>7} {:>7}   {:>7} {:>7} {:>7}   {:>9} {:>9}",
        "finger", "G_P", "G_D1", "G_D2", "002 G_P", "G_D1", "G_D2", "D1/P", "D2/P"
    );
    for f in &r.fingers {
        let (p, d1, d2) = (f.gains.proximal, f.gains.distal_free, f.gains.distal_wrap);
        let (pp, pd1, pd2) = (f.paper.proximal, f.paper.distal_free, f.paper.distal_wrap);
        println!(
            "{:<6} {p:>7.3} {d1:>7.3} {d2:>7.3}   {pp:>7.2} {pd1:>7.2} {pd2:>7.2}   {:>4.3}/{:<4.3} {:>4.2}/{:<4.2}",
            f.finger,
            d1 / p,
            pd1 / pp,
            d2 / p,
            pd2 / pp
        );
    }
    println!(
        "(002 does not give its gains' units; the ratios D1/P and D2/P, ours/002's, compare.)"
    );
    let joints: Vec<f64> = r
        .checks
        .iter()
        .flat_map(|c| c.joint_error_deg.iter().copied())
        .collect();
    let apertures: Vec<f64> = r
        .checks
        .iter()
        .filter_map(|c| c.aperture_error_mm.map(f64::abs))
        .collect();
    let (j, (jl, jh)) = mean_interval(&joints);
    let (a, (al, ah)) = mean_interval(&apertures);
    println!(
        "check on {} grasps (seeds {}–{}): joint error {j:.1}° (95% {jl:.1}–{jh:.1}), |aperture − width| {a:.1} mm (95% {al:.1}–{ah:.1}) over {} grasps with both fingers touching",
        r.checks.len(),
        r.checks.first().map_or(0, |c| c.seed),
        r.checks.last().map_or(0, |c| c.seed),
        apertures.len()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_gains_track_the_simulated_joints_of_a_free_close_and_a_caging_grasp() {
        let r = run(1000..1002).unwrap();
        let g: Vec<Gains> = r.fingers.iter().map(|f| f.gains).collect();
        for (f, gains) in r.fingers.iter().zip(&g) {
            // A finger that leads with its proximal joint and wraps once that one stops.
            assert!(
                gains.distal_free < gains.proximal / 2.0 && gains.distal_wrap > gains.proximal,
                "{f:?}"
            );
            assert!(f.wrap_frames >= 2, "{f:?}");
        }
        let hand = layout::layout(g[0], g[1]);
        // The empty grasp: the estimate follows the simulator's joints through the whole close.
        let empty = grasp(None, 7);
        let track = estimate_joints(&empty.record, &hand, &layout::THRESHOLDS);
        for t in 0..=crate::experiment::t42_rig::SAMPLES {
            for f in 0..2 {
                let (e, truth) = (track.at(t)[f], empty.joints[t][f]);
                assert!(
                    (e.proximal - truth[0]).abs() < 0.01,
                    "t {t} finger {f}: {e:?} vs {truth:?}"
                );
                assert!(
                    (e.distal - truth[1]).abs() < 0.01,
                    "t {t} finger {f}: {e:?} vs {truth:?}"
                );
            }
        }
        // The 70 mm cylinder it was fitted on: caged, and measured within 5 mm.
        let e = estimate(
            &grasp(Some(&CALIBRATION_CYLINDER), 8).record,
            &hand,
            &ParametricConfig::new(layout::THRESHOLDS),
        )
        .unwrap();
        assert_eq!(
            e.grasp_type,
            tendon_behaviors::classify::contacts::GraspType::Caging
        );
        let aperture = e.aperture.unwrap();
        assert!((aperture - 0.07).abs() < 0.005, "aperture {aperture}");
    }
}
