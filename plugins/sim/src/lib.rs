//! # tendon-sim — the simulated world
//!
//! A deterministic, seeded world in which every leaf of tendon is developed, tested and
//! measured, and in which each source document's experiment can be rerun (SEEDS-DIGEST.md):
//! a table and objects (boxes, cylinders, spheres, compounds) with mass, friction,
//! stiffness, IR reflectivity and texture; UR5, Barrett WAM and Baxter arms with their DH
//! kinematics; the BH8, ReFlex SF, ReFlex/T42 and Robotiq 3F hands with their actuation
//! and sensors; a wrist F/T and a palm mouse sensor; scripted agents (receiver, push, drop);
//! ground truth and outcome checks for tests and reports.
//!
//! The core here is plain Rust with no dependency on the plugin API; a driver layer maps
//! device commands and states onto [`world::World`]'s methods (`command_arm_joints`,
//! `command_arm_pose`, `hand_mut(..).command_actuators`, `hand_state`, `ft_reading`,
//! `mouse_read`, `step`, `truth`).
//!
//! ## Modules (one concept each)
//! - [`kinematics`]: DH chains ([`kinematics::dh`]), damped-least-squares IK
//!   ([`kinematics::ik`]), trapezoidal joint and Cartesian motion ([`kinematics::motion`]).
//! - [`arms`]: the three arm models (DH tables of hardware-protocols.md §10, limits) and the
//!   position servo.
//! - [`geometry`]: the parry3d boundary (nalgebra ↔ glam conversion, shapes as convex parts).
//! - [`objects`], [`world_file`]: objects, table, and the `trees/worlds/*.ron` format;
//!   [`placement`]: where a world puts its objects (noise, table, flush against another).
//! - [`hands`]: the generic underactuated finger model and one file per hand;
//!   [`hands::push`]: fingers and palm pushing free objects on the table.
//! - [`sensors`]: proximity (000), tactile (002/004), F/T (003), mouse (003), noise.
//! - [`grasp`]: the grasp (hold / slide / turn) model, a conic program over friction cones.
//! - [`agents`]: receiver, push, drop scripts.
//! - [`world`]: stepping; [`truth`]: ground truth, with the `outcomes` section reports
//!   embed; [`outcomes`]: lift-and-shake (run on a clone of the world), handover, fall
//!   caught; [`trial`]: a scripted approach–close–lift trial (benchmark unit).
//! - [`driver`]: the simulated devices behind `tendon-plugin-api`'s `Driver` trait, one
//!   shared world per (world file, seed), the lock-step rule (reads see the last step,
//!   commands take effect at the next), and [`driver::LockStep`], the plugin ABI's
//!   simulation interface (`sim/reset`, `sim/step`, `sim/truth`). The cdylib tendon loads is
//!   the thin `plugin/` crate, `tendon-sim-plugin`.
//!
//! ## Physical model and its simplifications
//!
//! **Determinism.** `World::new(spec, seed)` seeds ChaCha8 streams (stream 0: placement
//! noise, once; stream 1: sensor noise, drawn in a fixed order every step; stream 2: the
//! F/T's zero drift; stream 3: the objects' property spreads, once). No hash-map
//! iteration, no wall clock, no threads: the same world, seed and command sequence give a
//! bit-identical run (tested).
//!
//! **Arms** are position servos ([`arms`]): a motion plans a reference — joint-space moves a
//! synchronised trapezoidal profile within each joint's speed and acceleration limits,
//! Cartesian moves a straight line (lerp + slerp) solved by DLS IK each step (0.2 mm / 1 mrad
//! tracking of the line), speed commands, timed trajectories and servo streams their own —
//! and each joint follows its reference through a second-order loop (natural frequency and
//! damping per arm, stated assumptions: UR5 40 rad/s, ζ 0.7; WAM 30 rad/s, ζ 0.6; Baxter
//! 15 rad/s, ζ 0.5) with the reference's velocity fed forward, saturated at the joint's speed
//! limit. So a streamed command lags and overshoots, a stop ramps down at the joints'
//! acceleration limits, and a move ends once the joints have settled on its end (0.1 mrad,
//! 2 mrad/s), where they are then held exactly. No link dynamics: the loop
//! is the same whatever the arm carries or where it stands, and a load does not deflect it.
//! A push on the arm is felt by the F/T sensor but does not deflect the arm. **Payload:** an
//! arm that carries more than its rated payload ([`arms::ArmModel::payload`]: UR5 5 kg, WAM
//! 4 kg, Baxter 2.2 kg; counted as a rating counts it, the hand included: its mass plus
//! every object it holds, statically) protective-stops where it is, as its controller would.
//! Its driver then reports a fault it can be reset from on every read and every motion
//! write; [`world::World`] refuses its motion commands; a `ResetFault` is taken only once
//! the load is within the rating again (the hand let go) and applies at the next step. A world
//! reset clears the stop, and the host then resets the fault it held the device in
//! (`PluginSimulation::reset`): a trial does not inherit it.
//! *Simplification:* the speed of the motion does not matter (no dynamic overload).
//!
//! **Fingers** are planar serial chains of capsules driven by one actuator coordinate each.
//! The T42's tendon-driven ReFlex fingers (002) follow a torque balance
//! ([`hands::tendon`]): at each tendon excursion the joints take the least-energy state of
//! the joint springs and the compressed contacts that the tendon allows (a contact's force
//! is its compression times the pad's and object's series stiffness), followed continuously
//! from the last state; the MX-28 stalls where the tension reaches its torque limit, scaled
//! by the commanded effort. *Simplifications:* these fingers push no free object yet (an
//! object they press on stays put), the cells see only the compression at each link's
//! deepest contact, and joint friction and the servo's own compliance are left out.
//! The other hands' fingers move through per-joint transmission rates. Underactuation
//! (003's ReFlex SF, 004) and the BH8's TorqueSwitch (000) share one rule: a link that touches stops itself and every joint
//! proximal to it; distal joints continue at their wrap rates; when nothing can move, further
//! actuator travel stretches the series spring of drive and object (`k_series = k_drive ·
//! k_obj / (k_drive + k_obj)`) into grip force, up to the finger's force limit, where the
//! actuator stalls (so soft objects let the actuator travel further — 002's stiffness cue).
//! The BH8's TorqueSwitch adds a clutch in front of the inner link: an inner link that touches
//! first presses on with the drive (the fingertip does not move) until its contact force
//! reaches the clutch's breakaway force (assumed 5 N: Barrett publishes it only as a curve),
//! then the clutch slips, the inner link holds where it stopped and keeps pressing with that
//! force, and the drive closes the fingertip alone until the finger opens again; a finger
//! commanded below the breakaway force stalls on its inner link, and an inner link pushes a
//! free object with no more than the breakaway force.
//! The force limit is the commanded effort of that finger (`JointTargets::efforts`), held to
//! its drive's limit; each finger moves at its own commanded speed (`velocities`, 0 or left
//! out: the drive's full speed), the spread at its own.
//! Contact stops are found by bisecting the joint increment (≤ 0.1 mm overshoot). The drive
//! force is shared among the touching links by fixed gains. The spread (pre-shape) drive
//! stops on contact too: it turns the spreading fingers no further than a link touches an
//! obstacle (bisected), never deeper into one it already presses, and turns on once the
//! obstacle has gone. *Simplifications:* no finger dynamics; a distal-only contact stops the
//! whole finger; the spread pushes nothing (every obstacle is immovable to it) and presses
//! with no force (the grasp model sees only the fingers' drives). A stopped finger whose stopped link no longer touches anything (the object was
//! pushed away, or released and settled) is free again and closes on from where it is.
//!
//! **Pushing** ([`hands::push`]): a free object resting on the table (not held) gives way to a
//! finger link or the palm pressing on it, quasi-statically and in the table plane. Only the
//! horizontal part of the contact normal pushes (direction u; a contact within ~17° of
//! vertical pushes nothing, the table carries it). Sliding needs `F_slide = μ (m g + F_down)`
//! horizontally (μ = √(μ_object μ_table), F_down the downward part of the push); tipping over
//! the footprint's edge in the push direction needs `F_tip = m g · lever / h` (lever from the
//! centre of mass to that edge, h the contact height; spheres do not tip). A closing finger
//! can press up to its actuator's force limit; links and palm carried into the object by the
//! arm (a position servo) have no limit. If the pusher can supply more than the smaller of the
//! two, it keeps its motion and the object gives way: it slides just clear of the pusher
//! (turning about z through the contact by `s b / (c² + b²)` for a push at lever b off its
//! centre of mass, c half its bounding radius), the pusher pressing with the friction limit;
//! or, if `F_tip < F_slide`, it tilts about the edge as the pusher advances and, once its
//! centre of mass passes over the edge, is knocked over — turned to 90° and laid on the
//! table, a discrete event flagged in the truth (it stays a free object). A tilt that no
//! push or contact holds any more falls back upright. Otherwise the link stops on it as on any
//! obstacle, so the drive limit decides: a 15 N BH8 finger moves a 2 kg box (μ m g ≈ 9 N)
//! but not a 5 kg one (≈ 22 N). A finger touching the object from the far side (n · u <
//! −0.1) holds it back with its own force limit times −n · u, which adds to the force the
//! push needs: a finger closing harder than a backdrivable one across pushes the object into
//! it, and that finger gives way (it opens just clear of the object's new place and closes on
//! to it again). A BH8 finger (worm drive, not backdrivable), a finger open as far as it goes,
//! or the palm across blocks the push outright (the object is pinched and the grasp model
//! decides). A push that would
//! make the object interpenetrate another object (by more than 0.1 mm) is refused: the pushed
//! object stops, the other is treated as immovable, and the pusher stops on the first. An
//! object pushed until its centre of mass leaves the table falls. *Simplifications:* no
//! dynamics (no sliding on after the push, no tumbling beyond the one 90° knock, no rolling —
//! a cylinder lying on its side is knocked a quarter turn like a box); the table's friction
//! is one Coulomb force at the centre of mass, so the turning rule is a heuristic, not a
//! limit-surface solution; pushes do not chain (an object stops at another instead of pushing
//! it); links the arm carries into an object caught between other contacts stay
//! interpenetrating; finger pushes are resolved finger by finger within a step.
//!
//! **Placement and clutter** ([`placement`]). Objects may touch, never interpenetrate where
//! the file places them (checked, 1 mm tolerance); placement noise is drawn per object, so
//! independently placed objects need gaps that allow for it. An object flush against another
//! (`flush_against`) moves with that one's draw and is slid against it after the draws, so
//! the two stay in contact whatever sizes the property spread drew. Objects resting side by
//! side do not press on or rub against each other: a pushed object stops at its neighbour
//! (pushes do not chain), and lifting one drags nothing of the other (no friction between
//! objects); a held object is not stopped by objects it is carried into.
//!
//! **Fixed objects** (`fixed: true` in the world file, [`objects::ObjectSpec::fixed`]):
//! fixtures such as 000 §III-A's calibration card on a post. One stays exactly at its placed
//! pose for the whole run — absolute with `on_table: false`; with `on_table: true` "fixed where
//! it rests" (placed like a resting object, z the gap above the table top, and kept there
//! even with a gap); placement noise, if the file gives any, is applied once as to any object.
//! Its motion state is [`objects::ObjectMotion::Fixed`]: no gravity, never pushed, tipped,
//! grasped, lifted or dropped (the grasp model skips it; `lifted`, `dropped`, `pushed` stay
//! false). The hands treat it like the table: an immovable obstacle that stops the links that
//! touch it (the series spring uses the object's `stiffness`), whose contact forces the wrist
//! F/T feels as it feels table contacts; a pushed free object stops against it. Proximity,
//! tactile and mouse sensors see it with its reflectivity and texture like any object. World
//! files may not name a fixed object in a `Receiver` or `Drop` agent. *Simplification:* a
//! falling or held object passes through it, as through any other object.
//!
//! **Grasp** ([`grasp`]): a wrench problem per object and hand, solved as a conic program
//! with `clarabel`. The hand must supply `F_req = m (a_palm − g) − F_receiver` through the
//! centre of mass. Each finger contact presses with its drive's squeeze N, may take up to its
//! drive limit more along its normal or unload, keeps its friction in its own cone
//! `‖f_t‖ ≤ μ (N − unloading)` (μ = √(μ_object μ_pad)) and resists torsion up to
//! `(3π/16) μ a N` over its Hertzian patch; the palm only pushes. Friction is bounded by the
//! commanded squeeze, not by the drive limit. The grasp holds when the whole 6-D wrench is
//! balanced; otherwise the least-squares residual (Gauss's constraint, at kinetic friction
//! 0.8 μ) gives the object's slide and its turn in the hand about the contacts' centroid, and
//! it falls once no finger presses. A resting or falling object becomes held when a hand's
//! contacts carry its force (it may still turn in the hand: an off-centre pinch swings the
//! object down until the torsion holds it). The last solution that held, corrected to the new
//! load and checked against every constraint, certifies the next step without a solve.
//! *Simplifications:* quasi-static (no contact dynamics; the palm's angular acceleration is
//! neglected); load-induced normal force buys no friction (conservative on slanted faces);
//! the palm has no friction; the object's inertia is that of a sphere of radius of gyration
//! half its bounding radius; objects move on the
//! table only when pushed (above) and do not bounce; a falling object lands with its
//! orientation unchanged on the table or the floor; only a pushed object collides with
//! others (world files must place them apart; a falling or held object passes through
//! others).
//!
//! **Sensors.** Proximity (000): `R(d) = (1 − e^{−(d/d_n)³})/(d + d_0)²`, peak ≈ 3 mm, far
//! field ≈ 1/d², scaled by reflectivity plus a specular lobe (`gloss`, `roughness`) and
//! cos(incidence), cone of five rays; each hand's pairs have their own gains, drawn from its
//! `serial`; the emitter-on and -off reads each see the world's `ambient_ir` with flicker and
//! shot noise and are clipped to 10 bits before the background subtraction; sensors inset
//! 4 mm ([`sensors::proximity`]). Tactile: Hertzian patch pressure at each cell centre × cell
//! area, patch widened by the pad layer; each cell also reads 8% of its neighbours' load
//! through the rubber, and 2% of a hand's cells (drawn from its `serial`) are dead.
//! F/T: the wrench the hand exerts on the sensor (hand weight and inertia, the held
//! object's supported load including the receiver's pull, pushes, table contacts), in a
//! frame at the flange with the palm's orientation (z = approach), with bias, noise and the
//! Gamma's ranges. Mouse: counts of the surface motion in front of the palm at its cpi,
//! nothing beyond `range` or on textureless surfaces, idle after `idle_after` with the first
//! motion lost while waking, ±127 per read; count noise `noise_counts` (σ in counts per
//! 10 ms of tracking, a random walk on the sub-count remainder, default 0.5) drawn from the
//! sensor-noise stream only while it counts a moving surface — none beyond range, when idle
//! or waking, or over a still surface — so a zero σ draws nothing and leaves the stream
//! (and every other sensor's noise) as without it.
//!
//! **Outcomes.** `World::truth` (what `sim/truth` serves) adds per object `handed_over`,
//! `fall_caught` and, for an object lifted in a hand, `shake_stable` / `shake_slipped`: the
//! default lift-and-shake test run by that arm on a clone of the world (≈ 50 ms of wall time
//! per lifted object on the 2-core VM), leaving the run bit-identical (tested).
//! `World::state_truth` is the same snapshot without the shake, for per-step use.
//!
//! **Agents** act by time and force only. The world never knows which behaviour or tree is
//! running: every outcome comes from contact forces, friction, gravity and the agents.
//!
//! Constants from the documents are named and cited where they are defined; values marked
//! `[recall]` or `[assumption]` are not from the documents and should be checked.

// Units are written in brackets, `[m]`, `[N]`; they are not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod agents;
pub mod arms;
pub mod driver;
pub mod geometry;
pub mod grasp;
pub mod hands;
pub mod kinematics;
pub mod objects;
pub mod outcomes;
pub mod placement;
pub mod sensors;
pub mod trial;
pub mod truth;
pub mod world;
pub mod world_file;
