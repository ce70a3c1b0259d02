//! The BT leaf wrappers that bind ports and devices to the algorithms.

pub mod calibrate;
pub mod device_moves;
pub mod hand_holds;
pub mod pretouch;

use tendon::tree::Registry;
use tendon::tree::leaf::{Action, Condition};
use tendon::tree::ports::PortSpec;
use tendon::tree::registry::{Category, Children, NodeKind};
use tendon::tree::value::{Type, Value};

use nalgebra::Vector3;

/// Adds the generic device leaves.
pub fn register(r: &mut Registry) {
    r.register(
        NodeKind::new(
            "HandHolds",
            Category::Condition,
            Children::None,
            "Succeeds if at least `fingers` of the hand's finger drives (its first `finger_joints` joints) push against a contact now (effort above `contact_effort`); fails with the reason otherwise. After a lift it tells a grasp that held from one that slipped or closed beside the object (`MoveHand` succeeds either way).",
            |a| Ok(Box::new(Condition(hand_holds::hand_holds(a)?))),
        )
        .port(PortSpec::read_device("hand", "hand", "the hand to check"))
        .port(PortSpec::literal("fingers", Type::Int, "fingers that must be in contact").with_default(2i64).with_range(1.0, 10.0))
        .port(PortSpec::literal("finger_joints", Type::Int, "how many of the hand's first joints are finger drives (a BH8: 3, then the spread)").with_default(3i64).with_range(1.0, 10.0))
        .port(PortSpec::literal("contact_effort", Type::Float, "a finger whose drive effort exceeds this is in contact (N)").with_default(0.5).with_range(0.0, 100.0)),
    );
    r.register(
        NodeKind::new(
            "MoveArmJoints",
            Category::Action,
            Children::None,
            "Moves the arm's joints to `positions` at `speed`, resending the command each tick; succeeds when the arm is at rest after accepting it. Fails with the reason on a rejected command, a lost device or stale data; halting stops the arm.",
            |a| Ok(Box::new(Action::new(device_moves::move_arm_joints(a)?))),
        )
        .port(PortSpec::commanded_device("arm", "arm", "the arm to move"))
        .port(PortSpec::literal("positions", Type::Vector, "joint targets (rad), one per joint").one_per_joint_of("arm"))
        .port(PortSpec::literal("speed", Type::Float, "joint speed (rad/s)").with_range(1e-6, f64::INFINITY))
        .port(PortSpec::literal("ramp_s", Type::Float, "time to reach `speed` from rest (s): each joint accelerates at speed / ramp_s, which the rig's max_acceleration limits").with_default(0.5).with_range(1e-3, 60.0))
        .port(PortSpec::output("reached", Type::Vector, "joint positions at rest")),
    );
    r.register(
        NodeKind::new(
            "MoveHand",
            Category::Action,
            Children::None,
            "Moves the hand's joints to `positions` at `speed` with at most `force`, resending each tick; succeeds when the hand is at rest (arrived, or stopped on contact) after accepting it. Fails with the reason on a rejected command, a lost device or stale data; halting stops the hand.",
            |a| Ok(Box::new(Action::new(device_moves::move_hand(a)?))),
        )
        .port(PortSpec::commanded_device("hand", "hand", "the hand to move"))
        .port(PortSpec::literal("positions", Type::Vector, "joint targets (m or rad), one per joint").one_per_joint_of("hand"))
        .port(PortSpec::literal("speed", Type::Float, "joint speed").with_range(0.0, f64::INFINITY))
        .port(PortSpec::literal("force", Type::Float, "the largest effort (N)").with_range(0.0, f64::INFINITY))
        .port(PortSpec::output("reached", Type::Vector, "joint positions at rest")),
    );
    r.register(
        NodeKind::new(
            "MoveTool",
            Category::Action,
            Children::None,
            "Moves the arm's tool in a straight line by `offset` (world frame, m) from where it is when the leaf starts, at `speed`; succeeds when the arm is at rest there. Fails with the reason on a rejected command, a lost device or stale data; halting stops the arm.",
            |a| Ok(Box::new(Action::new(device_moves::move_tool(a)?))),
        )
        .port(PortSpec::commanded_device("arm", "arm", "the arm to move"))
        .port(PortSpec::literal("offset", Type::Vec3, "displacement of the tool (m), world frame"))
        .port(PortSpec::literal("speed", Type::Float, "tool speed (m/s)").with_range(0.0, f64::INFINITY))
        .port(PortSpec::literal("ramp_s", Type::Float, "time to reach `speed` from rest (s): the tool accelerates at speed / ramp_s, which the rig's max_tool_acceleration_m_s2 limits").with_default(0.25).with_range(1e-3, 60.0))
        .port(PortSpec::output("reached", Type::Vector, "joint positions at rest")),
    );
    register_pretouch(r);
    register_calibration(r);
}

/// The calibration leaf of the pre-touch sensors (see [`calibrate`]).
fn register_calibration(r: &mut Registry) {
    r.register(
        NodeKind::new(
            "CollectCalibration",
            Category::Action,
            Children::None,
            "Records a calibration set of one BH8 finger's proximity sensors 1-3 (000 §III-A): holds the finger at `posture`, moves the palm so that the reference surface (`surface`: its frame, +z out of it) appears from the pad at every pose of a grid over distance and the two rotations (each row starting from the arm's starting joints), averages `samples` readings at each, and saves the set to `file`. Fails with the reason (the pose the arm refused, a device lost) and writes nothing then; halting stops the arm.",
            |a| Ok(Box::new(Action::new(calibrate::collect_calibration(a)?))),
        )
        .port(PortSpec::commanded_device("hand", "hand", "the hand with fingertip proximity sensors"))
        .port(PortSpec::commanded_device("arm", "arm", "the arm carrying it (its tool frame is the palm)"))
        .port(PortSpec::input("surface", Type::Pose, "the reference surface's frame (world; +z out of the surface)"))
        .port(PortSpec::literal("finger", Type::Int, "which finger (1-3)").with_default(3i64).with_range(1.0, 3.0))
        .port(PortSpec::literal("posture", Type::Float, "the finger's actuator position while recording (rad)").with_default(0.6).with_range(0.0, 2.5))
        .port(PortSpec::literal("max_distance", Type::Float, "largest distance of the grid (m); the grid starts at 0").with_default(0.04).with_range(0.005, 0.2))
        .port(PortSpec::literal("distances", Type::Int, "distances of the grid").with_default(21i64).with_range(2.0, 1000.0))
        .port(PortSpec::literal("x_rot", Type::Vector, "[least, largest] x_rot of the grid (degrees): what the arm reaches around the surface").with_default(Value::Vector(vec![-80.0, 80.0].into())))
        .port(PortSpec::literal("z_rot", Type::Vector, "[least, largest] z_rot of the grid (degrees)").with_default(Value::Vector(vec![-80.0, 80.0].into())))
        .port(PortSpec::literal("angle_step", Type::Float, "step of both rotations (degrees); it must divide each range").with_default(10.0).with_range(0.1, 90.0))
        .port(PortSpec::literal("samples", Type::Int, "readings averaged at each pose").with_default(4i64).with_range(1.0, 1000.0))
        .port(PortSpec::literal("speed", Type::Float, "tool speed between poses (m/s); lower it where the envelope refuses a tilting line's joint accelerations").with_default(0.1).with_range(0.005, 0.25))
        .port(PortSpec::literal("file", Type::Path, "where to save the set (RON), relative to the tree file"))
        .port(PortSpec::literal("description", Type::Str, "what was calibrated, saved in the file").with_default("a BH8 fingertip's proximity sensors 1-3, recorded by CollectCalibration"))
        .port(PortSpec::output("recorded", Type::Int, "poses recorded")),
    );
}

/// The pre-touch leaves of 000 (see [`pretouch`]).
fn register_pretouch(r: &mut Registry) {
    let surfaces = Type::Data(pretouch::SURFACE_ESTIMATE);
    r.register_data::<pretouch::SurfaceEstimate>(pretouch::SURFACE_ESTIMATE);
    let calibration = || {
        PortSpec::literal(
            "calibration",
            Type::Path,
            "calibration set of the fingertip proximity sensors (000 §III-A), path relative to the tree file",
        )
    };
    let reflectivity = || {
        PortSpec::input("reflectivity", Type::Float, "the object's IR brightness relative to the calibration surface: its peak reading over the calibration's (000 §III-A)").with_default(1.0).with_range(1e-6, 1e6)
    };
    let floor = || {
        PortSpec::literal(
            "detection_floor",
            Type::Float,
            "raw readings at or below this count as no return (counts; six times the simulated sensor's noise)",
        )
        .with_default(12.0)
        .with_range(0.0, 1023.0)
    };
    r.register(
        NodeKind::new(
            "Approach",
            Category::Action,
            Children::None,
            "Moves the palm (the arm's tool frame, through the hand's `mounted_on`) to the pre-grasp pose `standoff` back from `target` along `approach_axis` (in the target's frame), then straight in to `target` at `final_speed` (000 §V-C, 003's two-step approach). Fails with the reason if the straight final segment would bring the open hand (as `hand`'s driver describes it, or fingers `hand_reach` long) below `support_height`, on a rejected command, a lost device or stale data; halting stops the arm.",
            |a| Ok(Box::new(Action::new(pretouch::approach(a)?))),
        )
        .port(PortSpec::commanded_device("arm", "arm", "the arm carrying the hand"))
        .port(PortSpec::input("target", Type::Pose, "the grasp pose of the palm (world)"))
        .port(PortSpec::literal("standoff", Type::Float, "distance of the pre-grasp pose from the target (m)").with_default(0.10).with_range(0.0, 1.0))
        .port(PortSpec::literal("approach_axis", Type::Vec3, "direction of the final segment in the target's frame").with_default(Value::Vec3(Vector3::z())))
        .port(PortSpec::literal("speed", Type::Float, "tool speed to the pre-grasp pose (m/s)").with_default(0.15).with_range(0.0, 2.0))
        .port(PortSpec::literal("final_speed", Type::Float, "tool speed over the final segment (m/s)").with_default(0.05).with_range(0.0, 2.0))
        .port(PortSpec::literal("support_height", Type::Float, "height of the support surface the open hand must stay above (m, world z)").with_default(-1e9))
        .port(PortSpec::read_device("hand", "hand", "the hand on the arm, whose described open shape must stay above the support").with_default(Value::Str("hand".into())))
        .port(PortSpec::literal("hand_reach", Type::Float, "how far the open fingers reach out of the palm (m, palm z), for a hand that does not describe its open shape; 0: as its driver describes it").with_default(0.0).with_range(0.0, 0.5))
        .port(PortSpec::output("reached", Type::Vector, "arm joint positions at the target")),
    );
    r.register(
        NodeKind::new(
            "EstimatePose",
            Category::Action,
            Children::None,
            "Estimates the surface pose (distance, x_rot, z_rot) in front of each finger of a BH8 with fingertip proximity sensors with 000's belief-state grid filter, combining every reading over the hand's motion; writes the estimates and their spread to `surfaces` each cycle and runs until halted (put it in a Parallel beside PreTouchClose). Fails with the reason on a lost device or stale data.",
            |a| Ok(Box::new(Action::new(pretouch::estimate_pose(a)?))),
        )
        .port(PortSpec::read_device("hand", "hand", "the hand with fingertip proximity sensors"))
        .port(PortSpec::read_device("arm", "arm", "the arm carrying it (its tool frame is the palm)"))
        .port(calibration())
        .port(reflectivity())
        .port(PortSpec::literal("forgetting", Type::Float, "weight of old evidence per update, 1 = plain Bayes (000 §IV-E)").with_default(1.0).with_range(1e-3, 1.0))
        .port(PortSpec::output("surfaces", surfaces.clone(), "per finger: the expected surface pose seen from the pad now, its spread, and the plane in the world")),
    );
    r.register(
        NodeKind::new(
            "MeasureReflectivity",
            Category::Action,
            Children::None,
            "Measures a new object's IR reflectivity as 000 §III-A does: holds `finger` where its pad looks sideways (the others open), moves the palm slowly along the pad's normal until the pad touches the object's side (drive effort above `contact_effort`, or the reading no longer growing over `plateau` of travel), and writes the peak reading of sensors 1-3 over the calibration's peak to `reflectivity`; then moves the palm back and opens the hand. Run it with the palm above the object (after `Approach`). Fails with the reason if the finger touches with its peak at or below `detection_floor` (no optical return: a transparent or mirror-like object), if the palm travels `max_travel` (or runs 2 s over the time that takes) without a touch, saying whether the finger saw anything, if the fingers cannot reach the posture in 3 s, on a rejected command or a lost device; halting stops the arm and opens the hand.",
            |a| Ok(Box::new(Action::new(pretouch::measure_reflectivity(a)?))),
        )
        .port(PortSpec::commanded_device("hand", "hand", "the hand with fingertip proximity sensors"))
        .port(PortSpec::commanded_device("arm", "arm", "the arm carrying it (its tool frame is the palm)"))
        .port(calibration())
        .port(PortSpec::literal("finger", Type::Int, "which finger measures (1-3)").with_default(3i64).with_range(1.0, 3.0))
        .port(PortSpec::literal("speed", Type::Float, "palm speed towards the object (m/s)").with_default(0.01).with_range(1e-4, 0.1))
        .port(PortSpec::literal("max_travel", Type::Float, "farthest the palm moves looking for the side (m)").with_default(0.12).with_range(0.001, 0.5))
        .port(PortSpec::literal("plateau", Type::Float, "travel without a brighter reading that counts as touching (m)").with_default(0.003).with_range(1e-4, 0.05))
        .port(PortSpec::literal("contact_effort", Type::Float, "a finger whose drive effort exceeds this is touching (N)").with_default(0.5).with_range(0.0, 100.0))
        .port(floor())
        .port(PortSpec::literal("force", Type::Float, "effort limit of the hand's moves (N)").with_default(5.0).with_range(0.0, 100.0))
        .port(PortSpec::output("reflectivity", Type::Float, "the object's brightness relative to the calibration surface (written also when it fails for no optical return)")),
    );
    r.register(
        NodeKind::new(
            "PreTouchClose",
            Category::Action,
            Children::None,
            "Closes a BH8's fingers on an object without touching it first (000 §V): each finger keeps a desired gap to the surface, read from raw proximity readings normalised by the reflectivity and, once confident, from `surfaces` (EstimatePose); the gap shrinks from `initial_gap` (or, for an object too dark to be seen there, from where its parallel reading is twice `detection_floor`, if that is outside `final_gap`) to `final_gap` only while every finger keeps up, so they arrive together; meanwhile the arm centres the hand so the fingers bend equally (`reconfigure`). While another finger sees the object, a finger that sees nothing stops where its pad looks sideways and the palm moves towards its side (1 cm) and along the palm towards a seeing finger beside it (every blind finger holding until the palm has moved that far), then it closes on blind; touching the object counts as arriving, and a finger that touched stays there for the rest of the close. Succeeds at `final_gap` with two opposed fingers seeing or touching the object. A finger that saw its surface keeps seeing it while its belief is confident or its brightest reading stays above three quarters of `detection_floor`. Fails with the reason if a finger touches something while no finger sees anything and none saw a surface earlier in the close (transparent or mirror-like, or an edge out of the sensors' view), closes its range without anything seen, or the close ends without two opposed fingers on the object. Halting stops the arm and opens the hand.",
            |a| Ok(Box::new(Action::new(pretouch::pretouch_close(a)?))),
        )
        .port(PortSpec::commanded_device("hand", "hand", "the hand with fingertip proximity sensors"))
        .port(PortSpec::commanded_device("arm", "arm", "the arm carrying it (its tool frame is the palm)"))
        .port(calibration())
        .port(reflectivity())
        .port(PortSpec::input("surfaces", surfaces, "EstimatePose's estimates"))
        .port(PortSpec::literal("initial_gap", Type::Float, "desired gap to start from (m)").with_default(0.02).with_range(0.0, 0.05))
        .port(PortSpec::literal("final_gap", Type::Float, "desired gap to end at (m)").with_default(0.002).with_range(-0.01, 0.05))
        .port(PortSpec::literal("gap_rate", Type::Float, "how fast the desired gap shrinks (m/s)").with_default(0.01).with_range(1e-4, 0.5))
        .port(PortSpec::literal("sync_tolerance", Type::Float, "the gap shrinks only while every finger is within this of it (m)").with_default(0.004).with_range(1e-4, 0.05))
        .port(PortSpec::literal("max_speed", Type::Float, "fastest pad speed towards or away from the surface (m/s)").with_default(0.05).with_range(1e-4, 0.5))
        .port(PortSpec::literal("search_speed", Type::Float, "pad closing speed while a finger sees nothing (m/s)").with_default(0.02).with_range(0.0, 0.5))
        .port(PortSpec::literal("reconfigure", Type::Bool, "run the kinematic configuration controller (000 §V-B)").with_default(true))
        .port(floor())
        .port(PortSpec::literal("contact_effort", Type::Float, "a finger whose drive effort exceeds this is touching (N)").with_default(0.5).with_range(0.0, 100.0))
        .port(PortSpec::literal("force", Type::Float, "effort limit of the closing fingers (N)").with_default(5.0).with_range(0.0, 100.0))
        .port(PortSpec::output("palm", Type::Pose, "the palm pose when the close ended, success or not: where the configuration controller had centred the hand (a retry can re-approach there)"))
        .port(PortSpec::output("observed_peak", Type::Float, "brightest reading seen, relative to the calibration's peak (a lower bound on the object's reflectivity)")),
    );
}
