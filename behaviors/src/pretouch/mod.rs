//! Pre-touch reactive grasping with fingertip optical proximity sensors (seed 000: Barrett
//! BH8 on a WAM, three TCND5000 emitter/detector pairs in a triangle on each fingertip).
//!
//! The algorithms of the system, as plain modules that know nothing of trees, devices or a
//! particular hand: a leaf supplies each finger's *pad frame* pose (`surface_pose`) from its
//! hand's kinematics, and raw readings of sensors 1–3.
//!
//! ```text
//!   calibration rig ──► CalibrationSet ──► ForwardModel (LWLR) ──tabulate──► ForwardTable
//!     (§III-A)           calibration.rs      lwlr.rs (§IV-D)                  lwlr.rs
//!                                                                               │ C(s)
//!   raw readings o_t ──► Reflectivity::normalise ──► 1..100 ─┐                  ▼
//!   (sensors 1–3)        (peak value, §III-A)                ├──► BeliefFilter (§IV-C, E)
//!   pad pose a_t ────────────────────────────────────────────┘     belief.rs
//!   (hand kinematics)                                                │ E\[s\], spread
//!                                                                    ▼
//!   raw, normalised ──────────────► FingerDistanceController (§V-A) ──► finger motions
//!                                    finger_distance.rs
//!   finger joints ────────────────► KinematicConfigurationController (§V-B) ──► hand frame
//!                                    kinematic_configuration.rs
//!   target grasp pose ────────────► approach.rs: pre-grasp pose, straight final segment
//! ```
//!
//! Read top to bottom, this is the paper's pipeline: calibrate once on a reference surface;
//! estimate a new object's reflectivity from its peak reading; combine readings taken over
//! the hand's motion into a belief over each finger's surface pose; close the fingers on
//! raw readings first and on the belief's distance once it is confident, at a steadily
//! decreasing gap so they touch together; meanwhile move the hand to keep every finger near
//! the middle of its range.
//!
//! Units: metres and radians everywhere; readings raw (counts) or on 000's 1..100 scale,
//! as each function says.
//!
//! The simulated BH8's calibration set ships as `trees/calibration/sim_bh8_proximity.ron`
//! (generated from `tendon-sim`'s proximity model by `behaviors/tests/sim_calibration.rs`,
//! which also checks the file still matches the simulator).
//!
//! # Cost
//!
//! `cargo bench -p tendon-behaviors --bench belief_update -- --warm-up-time 1
//! --measurement-time 3` (shipped calibration, default 20 × 31 × 31 belief grid, three
//! sensors), on the 2-vCPU build machine (AVX2 and FMA) while other work ran (load average
//! 1.3–1.8), 2026-12-12: one finger's update 61–65 µs (medians of two runs; 0.16–0.22 ms
//! before it was vectorised), a three-finger hand 0.19–0.26 ms; an estimate (expectation
//! and spread) ≈ 2 µs of a concentrated belief (orientations more than 30 nats below the
//! mode are skipped) and ≈ 50 µs of a broad one (after a single update). The precomputed
//! forward model (21 × 33 × 33 nodes × 3 sensors, `f32`) holds 274 524 bytes (268 KiB) and
//! takes ≈ 40 ms to tabulate, once; each finger's filter holds 102 KiB. Updates and
//! estimates allocate nothing (`tests/belief_allocation.rs`). A CPU without AVX2 and FMA
//! runs the portable path of `belief`, which these figures do not cover.

pub mod approach;
pub mod belief;
pub mod blind_finger;
pub mod calibration;
pub mod finger_distance;
pub mod kinematic_configuration;
pub mod lwlr;
pub mod pose_grid;
pub mod surface_pose;

pub use belief::{BeliefEstimate, BeliefFilter, BeliefParams};
pub use calibration::{CalibrationRecorder, CalibrationSet, PeakEstimator, Readings, Reflectivity};
pub use lwlr::{ForwardModel, ForwardTable};
pub use pose_grid::{Axis, PoseGrid};
pub use surface_pose::SurfacePose;
