//! `Approach`: the pre-grasp pose and the straight final segment, as a leaf.

use nalgebra::{Isometry3, Point3, Vector3};
use tendon::tree::ports::Input;
use tendon::tree::registry::BuildArgs;
use tendon::tree::value::Pose;

use crate::leaves::device_moves::{self, DeviceMove};
use crate::pretouch::approach::{ApproachSpec, plan_approach};

/// Another hand, open, as the palm sphere and a fingertip sphere `reach` out of the palm on
/// its axis: all the check needs of it when the hand comes down palm first onto a flat
/// support, where every open fingertip is as low as the lowest.
pub fn open_hand_spheres(reach: f64) -> Vec<crate::pretouch::approach::HandSphere> {
    use crate::pretouch::approach::HandSphere;
    let tip_radius = 0.012_f64.min(reach / 2.0);
    vec![
        HandSphere {
            centre: Point3::new(0.0, 0.0, -0.02),
            radius: 0.045,
        },
        HandSphere {
            centre: Point3::new(0.0, 0.0, reach - tip_radius),
            radius: tip_radius,
        },
    ]
}

/// The open hand `hand` as its driver describes it (`DeviceDescription::open_envelope`).
fn described_open_hand(
    a: &BuildArgs,
    hand: &str,
) -> Result<Vec<crate::pretouch::approach::HandSphere>, String> {
    use crate::pretouch::approach::HandSphere;
    let link = device_moves::transport(a)?
        .link(hand)
        .map_err(|e| e.to_string())?;
    let description = link.info().description.as_ref();
    let envelope = description
        .map(|d| d.open_envelope.as_slice())
        .unwrap_or(&[]);
    if envelope.is_empty() {
        return Err(format!(
            "hand `{hand}` ({}) does not describe its open shape; give the fingers' reach out \
             of the palm as `hand_reach`",
            description.map_or("no description", |d| d.model.as_str())
        ));
    }
    Ok(envelope
        .iter()
        .map(|s| HandSphere {
            centre: Point3::from(s.centre),
            radius: s.radius_m,
        })
        .collect())
}

/// Builds an `Approach` leaf: the palm to the pre-grasp pose `standoff` back from `target`
/// along `approach_axis`, then straight in to the target, refusing a final segment that
/// would bring the open hand below `support_height` (the table top). The open hand is the
/// one `hand`'s driver describes, unless `hand_reach` gives the fingers' reach.
pub fn approach(a: BuildArgs) -> Result<DeviceMove, String> {
    let target: Input<Pose> = a.input("target")?;
    let axis: Vector3<f64> = a.literal("approach_axis")?;
    let spec = ApproachSpec {
        standoff: a.literal("standoff")?,
        approach_axis: axis,
    };
    let speed: f64 = a.literal("speed")?;
    let final_speed: f64 = a.literal("final_speed")?;
    let support: f64 = a.literal("support_height")?;
    let reach: f64 = a.literal("hand_reach")?;
    let hand: std::sync::Arc<str> = a.literal("hand")?;
    let spheres = if reach > 0.0 {
        open_hand_spheres(reach)
    } else {
        described_open_hand(&a, &hand)?
    };
    // The plan is the palm's; the arm's tool goes where the hand's mount puts it. A hand
    // given by its reach alone may be no device of the rig: its palm is then the tool.
    let arm: std::sync::Arc<str> = a.literal("arm")?;
    let transport = device_moves::transport(&a)?;
    let mount = match transport.link(&hand) {
        Ok(link) => device_moves::palm_in_tool(&transport, &link, &arm)?,
        Err(_) if reach > 0.0 => Isometry3::identity(),
        Err(e) => return Err(e.to_string()),
    };
    let tool_of = mount.inverse();
    // Checked now, so a bad spec is a build error, not a failure at run time.
    plan_approach(&Isometry3::identity(), &spec).map_err(|e| e.to_string())?;
    device_moves::tool_move(
        a,
        Box::new(move |ctx, _now| {
            let target = target.get(ctx.bb).map_err(|e| e.to_string())?;
            let segment = plan_approach(&target.iso, &spec).map_err(|e| e.to_string())?;
            segment
                .check_clear(&spheres, 0.002, |p| p.z - support)
                .map_err(|e| format!("{e} (support surface at z = {support} m)"))?;
            Ok(vec![
                (segment.start * tool_of, speed),
                (segment.end * tool_of, final_speed),
            ])
        }),
        device_moves::TOOL_RAMP_S,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hands::Bh8;
    use crate::hands::bh8::{self, FINGERS};

    /// The open BH8 as spheres in the palm frame (the palm and each open fingertip), as the
    /// leaf checked it before hands described their open shape.
    fn bh8_open_hand_spheres() -> Vec<crate::pretouch::approach::HandSphere> {
        use crate::pretouch::approach::HandSphere;
        let kin = Bh8;
        let mut s = vec![HandSphere {
            centre: Point3::new(0.0, 0.0, -0.02),
            radius: 0.045,
        }];
        for f in 0..FINGERS {
            let tip = kin.outer_link(f, 0.0, 0.0) * Point3::new(0.0, 0.0, 0.04);
            s.push(HandSphere {
                centre: tip,
                radius: bh8::FINGER_RADIUS + 0.005,
            });
        }
        s
    }

    use nalgebra::{Translation3, UnitQuaternion};

    /// Whether a palm-down approach ending with the palm at height `z` keeps the open hand
    /// (`spheres`) above a table top at 0.75.
    fn clears_table(spheres: &[crate::pretouch::approach::HandSphere], z: f64) -> bool {
        let target = Isometry3::from_parts(
            Translation3::new(0.5, 0.0, z),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let segment = plan_approach(&target, &ApproachSpec::default()).unwrap();
        segment.check_clear(spheres, 0.002, |p| p.z - 0.75).is_ok()
    }

    #[test]
    fn long_open_fingers_are_kept_off_the_table_when_their_reach_is_given() {
        // A Robotiq 3F's open fingers reach 0.127 m out of the palm: a palm stopping 10 cm
        // over the table would put them 2.7 cm into it, which the BH8's shape cannot see.
        let long = open_hand_spheres(0.127);
        assert!(clears_table(&bh8_open_hand_spheres(), 0.85));
        assert!(!clears_table(&long, 0.85));
        assert!(!clears_table(&long, 0.876));
        assert!(clears_table(&long, 0.885));
    }
}
