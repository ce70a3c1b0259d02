//! Quasi-static grasp model: does the hand's contact set support the load on the object?
//!
//! The force the hand must apply for the object to follow it is
//! `F_req = m (a − g) − F_agents` (a: the palm's acceleration, g: gravity, F_agents: a
//! receiver's pull). The fingers press with normal forces N_i along n_i (hand → object),
//! whose sum G = Σ N_i n_i is the grip's net push (zero for an opposed grasp). What remains,
//! `r = F_req − G`, is first taken by extra normal force where a contact can push more (the
//! palm always can; a finger up to its drive limit), then by Coulomb friction,
//! `|r_t| ≤ μ Σ N_i`. If the residual exceeds the friction capacity the object slips relative
//! to the hand, accelerated by the excess over kinetic friction (μ_k = KINETIC_RATIO · μ).
//! This is a conservative lumped form of the friction-cone test (each contact's cone is
//! pooled); it needs no optimisation, is deterministic and decides outcomes only from
//! forces — never from which behaviour is running.

use nalgebra::Vector3;

use crate::hands::{LinkContact, PALM};

/// Kinetic / static friction ratio.
pub const KINETIC_RATIO: f64 = 0.8;

/// One contact as the grasp model sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspContact {
    /// Unit normal from hand into object.
    pub normal: Vector3<f64>,
    /// Normal force pressed by the drive [N].
    pub force: f64,
    /// How much more the contact can push along its normal [N] (palm: unbounded).
    pub reserve: f64,
}

impl GraspContact {
    /// From a hand contact and the finger's drive limit.
    pub fn from_link(c: &LinkContact, max_force: f64) -> Self {
        if c.finger == PALM {
            Self {
                normal: c.normal,
                force: 0.0,
                reserve: f64::INFINITY,
            }
        } else {
            Self {
                normal: c.normal,
                force: c.force,
                reserve: (max_force - c.force).max(0.0),
            }
        }
    }
}

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspEvaluation {
    /// The load is supported without slip.
    pub holds: bool,
    /// Whether any contact presses at all (otherwise there is no grasp).
    pub pressed: bool,
    /// Force the hand actually applies to the object [N].
    pub applied: Vector3<f64>,
    /// Acceleration of the object relative to the hand when slipping [m/s²].
    pub slip_acceleration: Vector3<f64>,
    /// Friction capacity μ Σ N [N].
    pub friction_capacity: f64,
}

/// Evaluate contacts against the required force for an object of mass `mass` [kg].
pub fn evaluate(
    contacts: &[GraspContact],
    mu: f64,
    required: Vector3<f64>,
    mass: f64,
) -> GraspEvaluation {
    let total_n: f64 = contacts.iter().map(|c| c.force).sum();
    let pressed = total_n > 1e-9;
    let grip: Vector3<f64> = contacts.iter().map(|c| c.normal * c.force).sum();
    let mut r = required - grip;
    let mut extra = Vector3::zeros();
    // Palm supports first (unbounded), then fingers in order: deterministic.
    let mut order: Vec<usize> = (0..contacts.len()).collect();
    order.sort_by_key(|&i| {
        if contacts[i].reserve.is_infinite() {
            0
        } else {
            1
        }
    });
    for i in order {
        let c = &contacts[i];
        if c.reserve.is_infinite() && !pressed {
            continue; // a palm alone does not hold anything up against gravity sideways
        }
        let along = r.dot(&c.normal);
        if along > 0.0 {
            let take = along.min(c.reserve);
            r -= c.normal * take;
            extra += c.normal * take;
        }
    }
    let capacity = mu * total_n;
    let rn = r.norm();
    if pressed && rn <= capacity {
        return GraspEvaluation {
            holds: true,
            pressed,
            applied: required,
            slip_acceleration: Vector3::zeros(),
            friction_capacity: capacity,
        };
    }
    let kinetic = KINETIC_RATIO * capacity;
    let dir = if rn > 0.0 { r / rn } else { Vector3::zeros() };
    let friction = dir * kinetic.min(rn);
    let applied = grip + extra + friction;
    let unbalanced = r - friction;
    let slip = if mass > 0.0 {
        -unbalanced / mass
    } else {
        Vector3::zeros()
    };
    GraspEvaluation {
        holds: false,
        pressed,
        applied,
        slip_acceleration: slip,
        friction_capacity: capacity,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    fn pinch(force: f64) -> Vec<GraspContact> {
        vec![
            GraspContact {
                normal: Vector3::x(),
                force,
                reserve: 10.0,
            },
            GraspContact {
                normal: -Vector3::x(),
                force,
                reserve: 10.0,
            },
        ]
    }

    #[test]
    fn opposed_pinch_holds_while_friction_exceeds_the_weight() {
        // μ Σ N = 0.5 · 2 · 5 = 5 N holds 0.4 kg (3.9 N) but not 0.6 kg (5.9 N).
        let weight = |m: f64| Vector3::new(0.0, 0.0, m * G);
        assert!(evaluate(&pinch(5.0), 0.5, weight(0.4), 0.4).holds);
        let e = evaluate(&pinch(5.0), 0.5, weight(0.6), 0.6);
        assert!(!e.holds);
        assert!(
            e.slip_acceleration.z < 0.0,
            "slides down: {:?}",
            e.slip_acceleration
        );
    }

    #[test]
    fn a_palm_under_the_object_carries_weight_without_friction() {
        let mut c = pinch(1.0);
        c.push(GraspContact {
            normal: Vector3::z(),
            force: 0.0,
            reserve: f64::INFINITY,
        });
        assert!(evaluate(&c, 0.1, Vector3::new(0.0, 0.0, 5.0 * G), 5.0).holds);
    }

    #[test]
    fn no_pressed_contact_is_no_grasp() {
        let c = vec![GraspContact {
            normal: Vector3::z(),
            force: 0.0,
            reserve: f64::INFINITY,
        }];
        let e = evaluate(&c, 1.0, Vector3::new(0.0, 0.0, 1.0), 0.1);
        assert!(!e.holds && !e.pressed);
    }

    #[test]
    fn a_pull_along_the_grip_axis_is_resisted_by_the_finger_reserve() {
        // A receiver pulling along −x (required +x from the hand... the finger on the −x
        // side pushes +x) is taken by that finger's reserve, up to its limit.
        let req = Vector3::new(8.0, 0.0, 0.0);
        assert!(evaluate(&pinch(5.0), 0.2, req, 0.1).holds);
        let big = Vector3::new(30.0, 0.0, 0.0);
        assert!(!evaluate(&pinch(5.0), 0.2, big, 0.1).holds);
    }
}

/// A contact as the rotation check sees it: where, which way, how hard, how wide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchContact {
    /// Contact point, world.
    pub point: nalgebra::Point3<f64>,
    /// Unit normal from hand into object.
    pub normal: Vector3<f64>,
    /// Normal force [N].
    pub force: f64,
    /// Contact patch radius [m].
    pub patch_radius: f64,
}

/// A pinch too weak to stop the object turning about the grasp axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationSlip {
    /// A point on the grasp axis (midpoint of the opposed pair), world.
    pub axis_point: nalgebra::Point3<f64>,
    /// Unit axis direction, world.
    pub axis: Vector3<f64>,
    /// Load torque about the axis minus kinetic torsional friction [N·m] (signed along `axis`).
    pub net_torque: f64,
    /// Moment of inertia of the object about the axis [kg·m²].
    pub inertia: f64,
}

/// Distance from the grasp axis beyond which a contact blocks rotation about it [m].
pub const OFF_AXIS_BLOCK: f64 = 0.01;

/// In-hand rotation check. A grasp whose pressing contacts all lie near one line (a pinch)
/// can only resist a torque about that line by torsional friction, μ Σ N_i a_i over the
/// contact patches (a_i: patch radius); a contact off the line blocks the rotation by its
/// normal force (caged). `load` is the non-hand force on the object (gravity, inertia,
/// receiver) acting at `com`; `gyration` is the object's radius of gyration [m].
pub fn rotation_slip(
    contacts: &[PatchContact],
    mu: f64,
    com: &nalgebra::Point3<f64>,
    load: &Vector3<f64>,
    mass: f64,
    gyration: f64,
) -> Option<RotationSlip> {
    let pressing: Vec<&PatchContact> = contacts.iter().filter(|c| c.force > 0.0).collect();
    // The most opposed pair defines the grasp axis.
    let mut best: Option<(usize, usize, f64)> = None;
    for i in 0..pressing.len() {
        for j in i + 1..pressing.len() {
            let opp = -pressing[i].normal.dot(&pressing[j].normal);
            if opp > 0.5 && best.is_none_or(|b| opp > b.2) {
                best = Some((i, j, opp));
            }
        }
    }
    let (i, j, _) = best?;
    let (a, b) = (pressing[i].point, pressing[j].point);
    let span = b - a;
    if span.norm() < 1e-6 {
        return None;
    }
    let axis = span.normalize();
    let mid = nalgebra::center(&a, &b);
    // Every contact, pressing or a passive support, must lie near the axis.
    if contacts.iter().any(|c| {
        let r = c.point - mid;
        (r - axis * r.dot(&axis)).norm() > OFF_AXIS_BLOCK
    }) {
        return None;
    }
    let tau = (com - mid).cross(load).dot(&axis);
    let capacity: f64 = pressing.iter().map(|c| mu * c.force * c.patch_radius).sum();
    if tau.abs() <= capacity {
        return None;
    }
    let r = com - mid;
    let d = (r - axis * r.dot(&axis)).norm();
    let inertia = mass * (d * d + gyration * gyration);
    let net = tau - tau.signum() * KINETIC_RATIO * capacity;
    Some(RotationSlip {
        axis_point: mid,
        axis,
        net_torque: net,
        inertia,
    })
}

#[cfg(test)]
mod rotation_tests {
    use super::*;
    use nalgebra::Point3;

    fn pinch_at_x(force: f64) -> Vec<PatchContact> {
        vec![
            PatchContact {
                point: Point3::new(0.0, -0.03, 0.0),
                normal: Vector3::y(),
                force,
                patch_radius: 0.005,
            },
            PatchContact {
                point: Point3::new(0.0, 0.03, 0.0),
                normal: -Vector3::y(),
                force,
                patch_radius: 0.005,
            },
        ]
    }

    #[test]
    fn an_off_centre_pinch_turns_under_gravity_unless_squeezed_hard() {
        // Grasp axis along y through the origin; the centre of mass 10 cm out along x:
        // gravity's torque about y is m g 0.1.
        let com = Point3::new(0.1, 0.0, 0.0);
        let load = Vector3::new(0.0, 0.0, -0.3 * 9.81);
        let slip = rotation_slip(&pinch_at_x(5.0), 0.8, &com, &load, 0.3, 0.05).expect("turns");
        assert!((slip.axis.y.abs() - 1.0).abs() < 1e-12);
        // τ = (r × F)·y = (0.1 x̂ × −2.94 ẑ)·ŷ = +0.294 N·m; capacity 2·0.8·5·0.005 = 0.04.
        assert!(
            (slip.net_torque - (0.2943 - 0.8 * 0.04)).abs() < 1e-3,
            "{}",
            slip.net_torque
        );
        assert!(
            rotation_slip(&pinch_at_x(5.0), 0.8, &Point3::origin(), &load, 0.3, 0.05).is_none(),
            "centred"
        );
        assert!(
            rotation_slip(&pinch_at_x(100.0), 0.8, &com, &load, 0.3, 0.05).is_none(),
            "squeezed"
        );
    }

    #[test]
    fn a_third_contact_off_the_axis_blocks_the_rotation() {
        let mut c = pinch_at_x(5.0);
        c.push(PatchContact {
            point: Point3::new(0.0, 0.0, 0.04),
            normal: -Vector3::z(),
            force: 5.0,
            patch_radius: 0.005,
        });
        let com = Point3::new(0.1, 0.0, 0.0);
        assert!(rotation_slip(&c, 0.8, &com, &Vector3::new(0.0, 0.0, -3.0), 0.3, 0.05).is_none());
    }
}
