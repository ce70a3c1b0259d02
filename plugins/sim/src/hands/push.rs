//! Pushing free objects: what a finger link or the palm does to an object resting on the table
//! that it presses on (not held).
//!
//! Quasi-static and planar. A pusher (a closing finger link, whose drive can press up to its
//! force limit; or the palm / a link carried into the object by the arm, a position servo with
//! no force limit) meets an object resting on the table along the contact normal `n` (hand →
//! object); only its horizontal part `n_h` pushes, in the direction `u = n_h / |n_h|`. The
//! horizontal force needed to make the object slide is the table's static friction plus
//! whatever opposes the push from the other side:
//!
//! `F_slide = μ (m g + F_down)`, μ = √(μ_object μ_table),
//!
//! where `F_down` is the downward part of the pusher's force. A finger touching the object
//! from the far side (`n_j · u < −0.1`) holds it back with up to its drive's force limit times
//! `−n_j · u`, which adds to the force needed, so a finger closing harder than the one across
//! pushes the object into it (each finger presses with its own commanded effort), and that
//! finger is backdriven: it opens just far enough to clear the object's new place, then closes
//! on to it again ([`Hand::give_way`]). A finger that is not backdrivable (the BH8's worm
//! drives), one open as far as it goes, or the palm on the far side holds it back without
//! limit: the object is pinched, nothing pushes it, and the grasp model decides what the pinch
//! does (links the arm carries into an object caught between them stay interpenetrating, as
//! before this model). The force needed to tip it over the support
//! edge in the push direction is `F_tip = m g · lever / h` (lever: horizontal distance from the
//! centre of mass to the edge of the footprint along `u`; h: height of the contact above the
//! table); spheres do not tip. If the pusher can supply more than `min(F_slide, F_tip)`
//! horizontally, it keeps its motion and the object gives way:
//!
//! - `F_tip < F_slide`: the object tips about the support edge: it is turned about the edge
//!   by `Δφ = s / h` (s: the pusher's advance into it, see below), so the pusher keeps its
//!   motion. The tilt is kept while the push goes on; once the centre of mass passes over the
//!   edge the object is knocked over — turned on to 90° and laid on the table (a discrete
//!   event). If the push stops first, or other contacts come to oppose it (fingers closing
//!   from the other side), it does not fall: the world sets a tilted object that no push
//!   holds back upright, and a grasp holds it as it is. A later push acts about the same
//!   edge: the way the object leans it tips it on, against that it lets it back down by
//!   `s / h` towards upright, and across it (within 45° of the edge) it is blocked;
//! - otherwise it slides: it is translated along `u` just far enough to clear the pusher
//!   (`s = depth / |n_h|`), and turned about z through the contact point by
//!   `Δθ = s · b / (c² + b²)` (b: signed lever of the push about the centre of mass, c: half
//!   the object's bounding radius, a stand-in for the support's radius of gyration), so an
//!   off-centre push turns the object towards the push; the pusher's normal force is the
//!   friction limit `F_slide / |n_h|`.
//!
//! A move that would make the object interpenetrate another object (by more than
//! [`BLOCK_DEPTH`]) is refused: the object stops and the pusher stops on it as on any obstacle.
//! Otherwise the pusher stops (the finger's ordinary contact stop). Nearly vertical pushes
//! (`|n_h| <` [`MIN_PUSH_SLOPE`], a link pressing down on the top) are carried by the table and
//! push nothing.

use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2};

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use super::{Hand, Obstacle, ObstacleId, PALM, TOUCH_TOLERANCE};

/// How a free object resting on the table resists a push (world → hand, one per obstacle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pushable {
    /// Weight m g [N].
    pub weight: f64,
    /// Friction coefficient against the table, √(μ_object μ_table).
    pub mu: f64,
    /// Centre of mass in the object frame [m].
    pub com: Point3<f64>,
    /// Height of the table top [m].
    pub table_z: f64,
    /// Whether it can tip over an edge (spheres cannot).
    pub can_topple: bool,
    /// Radius about the object origin that contains it [m].
    pub radius: f64,
    /// A tip in progress from earlier steps.
    pub tilt: Option<Tilt>,
}

/// A tip in progress: the object turned by `angle` about a support edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tilt {
    /// A point on the edge, world [m].
    pub edge: Point3<f64>,
    /// The edge direction (the rotation axis, z × push direction).
    pub axis: Unit<Vector3<f64>>,
    /// Angle turned so far [rad].
    pub angle: f64,
}

/// One push that moved an obstacle during a hand step (hand → world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushEvent {
    /// Which obstacle moved (its new pose is in the obstacle slice).
    pub obstacle: ObstacleId,
    /// It was knocked over (rather than slid or tipped).
    pub knocked_over: bool,
    /// The tip in progress after this push, if it is tipping.
    pub tilt: Option<Tilt>,
}

/// Horizontal share of the contact normal below which a contact pushes nothing.
pub const MIN_PUSH_SLOPE: f64 = 0.3;
/// Gap left between pusher and pushed object after a slide [m].
const CLEARANCE: f64 = 1e-5;
/// Interpenetration of two objects that blocks a push [m].
pub const BLOCK_DEPTH: f64 = 1e-4;
/// Height above the table at which the footprint's edge is probed [m].
const SUPPORT_PROBE: f64 = 1e-3;
/// Normal component along the push below which another contact opposes it.
const OPPOSED: f64 = -0.1;
/// Cosine between a push and the way a tipping object leans above which the push acts about
/// the tip's edge (on, or back); a push closer to across the edge is blocked.
const TILT_ALIGNED: f64 = FRAC_1_SQRT_2;

/// What the hand needs to push during a step.
pub(super) struct PushCtx<'p, 'b> {
    /// Per obstacle (parallel to the obstacle slice): how it resists, if it can be pushed.
    pub pushable: &'p [Option<Pushable>],
    /// Every object a pushed object may run into (its own entry is skipped by id).
    pub blockers: &'p [Obstacle<'b>],
    /// Pushes so far.
    pub events: Vec<PushEvent>,
    /// Tip in progress per obstacle (parallel to the obstacle slice).
    pub tilts: Vec<Option<Tilt>>,
    /// Backdrivable fingers a push moved an object into, to give way before the next
    /// finger moves ([`Hand::give_way`]).
    pub yielding: Vec<usize>,
}

/// The contact that pushes.
pub(super) struct Pusher {
    /// Finger index, or [`PALM`].
    pub finger: usize,
    /// Largest normal force it can press with [N] (infinite: carried by the arm).
    pub force_limit: f64,
    /// Contact point on the object, world.
    pub point: Point3<f64>,
    /// Unit normal from the hand into the object, world.
    pub normal: Vector3<f64>,
    /// Signed separation (negative: penetration) [m].
    pub distance: f64,
}

/// Horizontal distance from `com` to the edge of the object's footprint along `u` [m]
/// (0 if the probe misses).
fn support_lever(o: &Obstacle<'_>, com: &Point3<f64>, u: &Vector3<f64>, p: &Pushable) -> f64 {
    let reach = 2.0 * p.radius + 0.01;
    let origin = Point3::new(com.x, com.y, p.table_z + SUPPORT_PROBE) + u * reach;
    o.geometry
        .cast_ray(&o.pose, &origin, &(-u), 2.0 * reach)
        .map_or(0.0, |h| (reach - h.distance).max(0.0))
}

/// Whether `o` at `pose` would interpenetrate one of the blockers.
fn blocked(o: &Obstacle<'_>, pose: &Isometry3<f64>, blockers: &[Obstacle<'_>]) -> bool {
    let (lo, hi) = o.geometry.aabb(pose);
    blockers.iter().filter(|b| b.id != o.id).any(|b| {
        let (blo, bhi) = b.geometry.aabb(&b.pose);
        if (0..3).any(|k| hi[k] < blo[k] || lo[k] > bhi[k]) {
            return false;
        }
        o.geometry
            .contact(pose, b.geometry, &b.pose, 0.0)
            .is_some_and(|c| c.distance < -BLOCK_DEPTH)
    })
}

impl Hand {
    /// How hard the contacts on the far side of a push along `u` can hold `o` back
    /// (horizontally, along −u) [N], and which fingers give way if it moves: a backdrivable
    /// finger holds back with up to its force limit times the share of its normal along the
    /// push; a finger that is not backdrivable (a BH8's worm drive), one already open as far
    /// as it goes, or the palm (held by the arm) hold back without limit — the object is
    /// pinched.
    fn opposition(
        &self,
        finger: usize,
        o: &Obstacle<'_>,
        u: &Vector3<f64>,
        palm: &Isometry3<f64>,
    ) -> (f64, Vec<usize>) {
        let pinched = (f64::INFINITY, Vec::new());
        let one = std::slice::from_ref(o);
        let mut holding_back = 0.0;
        let mut yielding = Vec::new();
        for j in 0..self.fingers.len() {
            if j == finger {
                continue;
            }
            let m = &self.model.fingers[j];
            let frames = m.link_frames(self.spread, &self.fingers[j].joints);
            // The link that opposes most: one finger's links share its one drive.
            let along = frames
                .iter()
                .enumerate()
                .filter_map(|(l, fr)| self.link_contact(j, l, &(palm * fr), one))
                .filter(|(_, c)| c.distance <= TOUCH_TOLERANCE)
                .map(|(_, c)| -c.normal1.dot(u))
                .fold(f64::NEG_INFINITY, f64::max);
            if along > -OPPOSED {
                let fully_open = self.fingers[j].actuator <= m.actuator.range.0;
                if !m.actuator.backdrivable || fully_open {
                    return pinched;
                }
                holding_back += self.fingers[j].force_limit * along;
                yielding.push(j);
            }
        }
        if finger != PALM {
            let palm_pose = palm * Translation3::new(0.0, 0.0, -self.model.palm_half.z);
            if let Some(c) =
                self.palm_geom
                    .contact(&palm_pose, o.geometry, &o.pose, TOUCH_TOLERANCE)
                && c.distance <= TOUCH_TOLERANCE
                && c.normal1.dot(u) < OPPOSED
            {
                return pinched;
            }
        }
        (holding_back, yielding)
    }

    /// Finger `j`, backdriven by an object pushed into it, opens just far enough that none
    /// of its links presses into the obstacles (at most to its open end); it then closes
    /// again from there as its target says, and stops on the object's new surface.
    pub(super) fn give_way(&mut self, j: usize, palm: &Isometry3<f64>, obstacles: &[Obstacle<'_>]) {
        let m = &self.model.fingers[j];
        let st = &self.fingers[j];
        let joints_at = |back: f64| m.opened_joints(&st.joints, st.actuator - back);
        let presses = |joints: &[f64]| {
            m.link_frames(self.spread, joints)
                .iter()
                .enumerate()
                .any(|(l, fr)| {
                    self.link_contact(j, l, &(palm * fr), obstacles)
                        .is_some_and(|(_, c)| c.distance < 0.0)
                })
        };
        if !presses(&st.joints) {
            return;
        }
        // Bisect the actuator travel back to where nothing is pressed (2⁻¹⁶ of the travel).
        let (mut lo, mut hi) = (0.0, st.actuator - m.actuator.range.0);
        for _ in 0..16 {
            let mid = 0.5 * (lo + hi);
            if presses(&joints_at(mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let joints = joints_at(hi);
        let st = &mut self.fingers[j];
        st.joints = joints;
        st.actuator -= hi;
        st.excess = 0.0;
        st.stopped_upto = None;
        st.force_limited = false;
    }

    /// Try to resolve the pusher's penetration into obstacle `k` by moving the obstacle
    /// (module docs). On success the obstacle's pose is updated, the push is recorded, and the
    /// pusher's normal force is returned.
    pub(super) fn try_push(
        &self,
        k: usize,
        pusher: &Pusher,
        palm: &Isometry3<f64>,
        obstacles: &mut [Obstacle<'_>],
        ctx: &mut PushCtx<'_, '_>,
    ) -> Option<f64> {
        let p = ctx.pushable.get(k).copied().flatten()?;
        let n = pusher.normal;
        let nh = Vector3::new(n.x, n.y, 0.0);
        let slope = nh.norm();
        if slope < MIN_PUSH_SLOPE {
            return None;
        }
        let u = nh / slope;
        let o = obstacles[k];
        let limited = pusher.force_limit.is_finite();
        let (held_back, yielding) = self.opposition(pusher.finger, &o, &u, palm);
        if held_back.is_infinite() {
            return None;
        }
        let down = if limited {
            (-n.z).max(0.0) * pusher.force_limit
        } else {
            0.0
        };
        let slide = p.mu * (p.weight + down);
        let com = o.pose * p.com;
        let h = pusher.point.z - p.table_z;
        let lever = if p.can_topple && h > SUPPORT_PROBE {
            support_lever(&o, &com, &u, &p)
        } else {
            0.0
        };
        let tip = if lever > 0.0 {
            p.weight * lever / h
        } else {
            f64::INFINITY
        };
        // What opposes from the far side adds to whichever way the object would give.
        let need = slide.min(tip) + held_back;
        // Horizontal force the pusher can supply (infinite for the arm).
        if pusher.force_limit * slope <= need {
            return None;
        }
        let s = (-pusher.distance + CLEARANCE).max(0.0) / slope;
        // A tip in progress is about one edge: a push the way it leans tips it on about that
        // edge, a push against it lets it back down towards upright (gravity does the work),
        // and a push across it meets an object it cannot move about that edge.
        let leaning = ctx.tilts[k].map(|t| (t, u.dot(&t.axis.cross(&Vector3::z()))));
        if let Some((_, along)) = leaning
            && along.abs() <= TILT_ALIGNED
        {
            return None;
        }
        let about = |t: &Tilt, angle: f64| {
            Translation3::from(t.edge.coords)
                * UnitQuaternion::from_axis_angle(&t.axis, angle)
                * Translation3::from(-t.edge.coords)
                * o.pose
        };
        let tipping = leaning.is_some() || tip < slide;
        let mut knocked = false;
        let mut tilt = None;
        let pose = if let Some((t, along)) = leaning
            && along < 0.0
        {
            let back = (s / h).min(t.angle);
            tilt = (t.angle - back > 0.0).then_some(Tilt {
                angle: t.angle - back,
                ..t
            });
            about(&t, -back)
        } else if tipping {
            let t = ctx.tilts[k].unwrap_or(Tilt {
                edge: Point3::new(com.x, com.y, p.table_z) + u * lever,
                axis: Unit::new_normalize(Vector3::z().cross(&u)),
                angle: 0.0,
            });
            let about = |angle: f64| about(&t, angle);
            let dphi = s / h;
            let tilted = about(dphi);
            let dir = t.axis.cross(&Vector3::z());
            if (tilted * p.com - t.edge).dot(&dir) >= 0.0 || t.angle + dphi >= FRAC_PI_2 {
                // The centre of mass passed over the edge: it falls on to its side.
                knocked = true;
                let mut pose = about((FRAC_PI_2 - t.angle).max(0.0));
                pose.translation.z += p.table_z - o.geometry.min_z(&pose);
                pose
            } else {
                tilt = Some(Tilt {
                    angle: t.angle + dphi,
                    ..t
                });
                tilted
            }
        } else {
            let r = pusher.point - com;
            let b = r.x * u.y - r.y * u.x;
            let c = 0.5 * p.radius;
            let dtheta = s * b / (c * c + b * b);
            let pivot = Vector3::new(pusher.point.x, pusher.point.y, 0.0);
            Translation3::from(u * s + pivot)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dtheta)
                * Translation3::from(-pivot)
                * o.pose
        };
        if blocked(&o, &pose, ctx.blockers) {
            return None;
        }
        obstacles[k].pose = pose;
        ctx.tilts[k] = tilt;
        for j in yielding {
            if !ctx.yielding.contains(&j) {
                ctx.yielding.push(j);
            }
        }
        ctx.events.push(PushEvent {
            obstacle: o.id,
            knocked_over: knocked,
            tilt,
        });
        Some(need / slope)
    }

    /// Pushes by the arm: links and palm the arm carried into a pushable object (deeper than
    /// the touch tolerance) push it without force limit. Returns whether anything moved.
    pub(super) fn push_carried(
        &mut self,
        palm: &Isometry3<f64>,
        obstacles: &mut [Obstacle<'_>],
        ctx: &mut PushCtx<'_, '_>,
    ) -> bool {
        let mut moved: Vec<ObstacleId> = Vec::new();
        let contacts = std::mem::take(&mut self.contacts);
        for c in &contacts {
            if c.distance >= -TOUCH_TOLERANCE
                || !matches!(c.obstacle, ObstacleId::Object(_))
                || moved.contains(&c.obstacle)
            {
                continue;
            }
            let Some(k) = obstacles.iter().position(|o| o.id == c.obstacle) else {
                continue;
            };
            let pusher = Pusher {
                finger: c.finger,
                force_limit: f64::INFINITY,
                point: c.point,
                normal: c.normal,
                distance: c.distance,
            };
            if let Some(force) = self.try_push(k, &pusher, palm, obstacles, ctx) {
                moved.push(c.obstacle);
                if c.finger != PALM {
                    self.push_force[c.finger] = self.push_force[c.finger].max(force);
                }
            }
        }
        self.contacts = contacts;
        !moved.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Geometry, Primitive};

    fn obstacle(geometry: &Geometry, pose: Isometry3<f64>, i: usize) -> Obstacle<'_> {
        Obstacle {
            id: ObstacleId::Object(i),
            geometry,
            pose,
            stiffness: 1e4,
            optics: crate::sensors::proximity::Surface::matte(0.5),
        }
    }

    #[test]
    fn the_support_lever_is_the_footprint_edge_in_the_push_direction() {
        // A 10 × 6 × 4 cm box on a table at 0.75, yawed 90°: along +x its half width is 3 cm.
        let g = Geometry::single(Primitive::Cuboid {
            half: Vector3::new(0.05, 0.03, 0.02),
        });
        let pose = Isometry3::from_parts(
            Translation3::new(0.2, 0.1, 0.77),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2),
        );
        let o = obstacle(&g, pose, 0);
        let p = Pushable {
            weight: 1.0,
            mu: 0.5,
            com: Point3::origin(),
            table_z: 0.75,
            can_topple: true,
            radius: g.bounding_radius(),
            tilt: None,
        };
        let com = pose * p.com;
        let along_x = support_lever(&o, &com, &Vector3::x(), &p);
        let along_y = support_lever(&o, &com, &Vector3::y(), &p);
        assert!((along_x - 0.03).abs() < 1e-9, "{along_x}");
        assert!((along_y - 0.05).abs() < 1e-9, "{along_y}");
    }

    #[test]
    fn a_move_into_another_object_is_blocked_and_its_own_entry_is_skipped() {
        let g = Geometry::single(Primitive::Cuboid {
            half: Vector3::repeat(0.02),
        });
        let a = obstacle(&g, Isometry3::translation(0.0, 0.0, 0.02), 0);
        let b = obstacle(&g, Isometry3::translation(0.05, 0.0, 0.02), 1);
        let blockers = [a, b];
        // 1 cm gap: moving 0.9 cm is fine, 1.1 cm is not.
        assert!(!blocked(
            &a,
            &Isometry3::translation(0.009, 0.0, 0.02),
            &blockers
        ));
        assert!(blocked(
            &a,
            &Isometry3::translation(0.011, 0.0, 0.02),
            &blockers
        ));
    }
}
