//! Placing a world's objects when it is built: the world file's pose, the placement noise,
//! resting on the table, and objects placed flush against another (000 §V-C placed "some
//! objects flush against each other").
//!
//! A flush object ([`ObjectSpec::flush_against`]) moves with the object it names: it gets
//! that object's placement draw (the same shift and the same turn, about that object's
//! origin), so the pair stays as the file arranged it. Then it is slid along the horizontal
//! line from the other object's origin through its own, until the two just touch (a gap below
//! [`FLUSH_GAP`]). Sliding after the draws keeps the pair flush whatever sizes the property
//! spread drew. Its own placement noise must be zero: the pair is placed as one.
//!
//! No two objects may overlap where the file places them (more than [`OVERLAP_TOLERANCE`]):
//! [`overlap`] finds such a pair for [`crate::world_file::WorldSpec::validate`]. Placement
//! noise can still make two independently placed objects overlap; their gaps in a world file
//! must allow for it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::geometry::Geometry;
use crate::objects::{Object, ObjectMotion, ObjectSpec};

/// The largest gap between a flush object and the object it stands against [m].
pub const FLUSH_GAP: f64 = 5e-5;

/// How deep two objects may interpenetrate where a world file places them [m].
pub const OVERLAP_TOLERANCE: f64 = 1e-3;

/// The step of the inward march that finds a flush object's first contact [m]: finer than
/// any wall of the shipped shapes, so the march cannot step through one.
const MARCH_STEP: f64 = 2e-3;

/// A placement draw: a horizontal shift (x, y) [m] and a turn about the vertical [rad].
pub type Draw = (f64, f64, f64);

/// Builds `specs`' objects (their properties already drawn) where the world places them:
/// `draw` gives each object's placement draw from its noise (it is not called for a flush
/// object). An error names the object and what is wrong.
pub fn place_objects(
    specs: &[ObjectSpec],
    table_height: f64,
    mut draw: impl FnMut(&ObjectSpec) -> Draw,
) -> Result<Vec<Object>, (String, String)> {
    // Per object, the horizontal motion its draw gave it (nominal → placed).
    let mut moved: Vec<Isometry3<f64>> = Vec::with_capacity(specs.len());
    let mut objects: Vec<Object> = Vec::with_capacity(specs.len());
    for o in specs {
        let base = o.pose.isometry();
        let (mut pose, anchor) = match &o.flush_against {
            None => {
                let (dx, dy, dyaw) = draw(o);
                // Turned about its own origin, then shifted.
                let placed = Isometry3::from_parts(
                    Translation3::new(
                        base.translation.x + dx,
                        base.translation.y + dy,
                        base.translation.z,
                    ),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), dyaw) * base.rotation,
                );
                (placed, None)
            }
            Some(name) => {
                let i = specs
                    .iter()
                    .position(|x| &x.name == name)
                    .filter(|&i| i < objects.len())
                    .ok_or_else(|| {
                        (
                            o.name.clone(),
                            format!(
                                "object \"{}\" is flush against \"{name}\", which is not an object \
                                 earlier in the file",
                                o.name
                            ),
                        )
                    })?;
                (moved[i] * base, Some(i))
            }
        };
        moved.push(pose * base.inverse());
        let mut obj = Object::new(o.clone(), pose);
        if o.on_table {
            let lowest = obj.geometry.min_z(&pose);
            pose.translation.z += table_height + o.pose.xyz.2 - lowest;
        }
        if let Some(i) = anchor {
            let a = &objects[i];
            pose = slide_to_touch(&obj.geometry, &pose, &a.geometry, &a.pose).map_err(|m| {
                (
                    o.name.clone(),
                    format!(
                        "object \"{}\" flush against \"{}\": {m}",
                        o.name, a.spec.name
                    ),
                )
            })?;
        }
        obj.pose = pose;
        obj.initial_pose = pose;
        obj.rest_z = pose.translation.z;
        if !o.on_table || o.pose.xyz.2 > 1e-9 {
            obj.motion = ObjectMotion::Falling;
        }
        if o.fixed {
            // Held where it was placed: no gravity, whatever the gap (objects.rs).
            obj.motion = ObjectMotion::Fixed;
        }
        objects.push(obj);
    }
    Ok(objects)
}

/// `geometry` at `pose` moved along the horizontal line from `anchor_pose`'s origin through
/// its own until it just touches `anchor` (gap ≤ [`FLUSH_GAP`]): marched in from beyond both
/// bodies' bounding spheres to the first contact, then bisected, so that it stops at the
/// outside of the anchor (a bowl's wall), never in a cavity.
pub fn slide_to_touch(
    geometry: &Geometry,
    pose: &Isometry3<f64>,
    anchor: &Geometry,
    anchor_pose: &Isometry3<f64>,
) -> Result<Isometry3<f64>, String> {
    let mut u = pose.translation.vector - anchor_pose.translation.vector;
    u.z = 0.0;
    let d = u.norm();
    if d < 1e-6 {
        return Err("it stands where that object does: no side to be flush on".into());
    }
    let u = u / d;
    // Positions along u, measured from the anchor's origin (its horizontal offset kept).
    let start = pose.translation.vector - u * d;
    let at = |t: f64| {
        let mut p = *pose;
        p.translation.vector = start + u * t;
        p
    };
    let clear = |t: f64| {
        geometry
            .contact(&at(t), anchor, anchor_pose, 0.0)
            .is_none_or(|c| c.distance >= 0.0)
    };
    let far = geometry.bounding_radius() + anchor.bounding_radius() + MARCH_STEP;
    let (mut out, mut inside) = (far, far);
    while inside > 0.0 {
        inside = (out - MARCH_STEP).max(0.0);
        if !clear(inside) {
            break;
        }
        out = inside;
    }
    if clear(inside) {
        return Err("the two never touch along the line between them".into());
    }
    while out - inside > FLUSH_GAP {
        let mid = 0.5 * (out + inside);
        if clear(mid) {
            out = mid;
        } else {
            inside = mid;
        }
    }
    Ok(at(out))
}

/// The first pair of `objects` that interpenetrates by more than [`OVERLAP_TOLERANCE`], with
/// its depth [m].
pub fn overlap(objects: &[Object]) -> Option<(usize, usize, f64)> {
    for (i, a) in objects.iter().enumerate() {
        for (j, b) in objects.iter().enumerate().skip(i + 1) {
            let apart = (a.pose.translation.vector - b.pose.translation.vector).norm();
            if apart > a.bounding_radius + b.bounding_radius {
                continue;
            }
            if let Some(c) = a.geometry.contact(&a.pose, &b.geometry, &b.pose, 0.0)
                && c.distance < -OVERLAP_TOLERANCE
            {
                return Some((i, j, -c.distance));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::PlacementNoise;

    fn object(text: &str) -> ObjectSpec {
        ron::from_str(text).unwrap()
    }

    /// A 0.12 × 0.09 × 0.07 m box at (0.6, 0, on the table) and a 0.1 m cube flush against
    /// its +y side, given 5 cm too far.
    fn pair() -> Vec<ObjectSpec> {
        vec![
            object(
                "(name: \"box\", shape: Box(size: (0.12, 0.09, 0.07)), pose: (xyz: (0.6, 0.0, 0.0)), \
                 mass: 0.2)",
            ),
            object(
                "(name: \"cube\", shape: Box(size: (0.1, 0.1, 0.1)), pose: (xyz: (0.6, 0.145, 0.0)), \
                 mass: 0.2, flush_against: Some(\"box\"))",
            ),
        ]
    }

    fn gap(objects: &[Object]) -> f64 {
        let (a, b) = (&objects[0], &objects[1]);
        a.geometry
            .contact(&a.pose, &b.geometry, &b.pose, 1.0)
            .map(|c| c.distance)
            .unwrap()
    }

    #[test]
    fn a_flush_object_is_slid_against_its_neighbour_from_too_far_or_too_deep() {
        for y in [0.145, 0.08] {
            let mut specs = pair();
            specs[1].pose.xyz.1 = y;
            let placed = place_objects(&specs, 0.75, |_| (0.0, 0.0, 0.0)).unwrap();
            let g = gap(&placed);
            assert!((0.0..=FLUSH_GAP).contains(&g), "given y {y}: gap {g}");
            // Box half width 0.045 + cube half width 0.05, along +y, on the table.
            let p = placed[1].pose.translation.vector;
            assert!(
                (p.y - 0.095).abs() < 1e-4 && (p.x - 0.6).abs() < 1e-9,
                "{p}"
            );
            assert!((p.z - (0.75 + 0.05)).abs() < 1e-9, "{p}");
        }
    }

    #[test]
    fn a_flush_object_moves_and_turns_with_its_neighbours_draw_and_stays_flush_at_any_size() {
        let mut specs = pair();
        specs[0].placement_noise = PlacementNoise { xy: 0.02, yaw: 0.2 };
        let mut draws = 0;
        let placed = place_objects(&specs, 0.75, |_| {
            draws += 1;
            (0.01, -0.02, 0.3)
        })
        .unwrap();
        assert_eq!(draws, 1, "the flush object draws nothing of its own");
        let (a, b) = (&placed[0], &placed[1]);
        // The same turn: the cube's faces stay parallel to the box's.
        let relative = a.pose.rotation.inverse() * b.pose.rotation;
        assert!(relative.angle() < 1e-9, "{}", relative.angle());
        // Still on the box's +y side, in the box's turned frame.
        let local = a.pose.inverse() * nalgebra::Point3::from(b.pose.translation.vector);
        assert!(
            (local.y - 0.095).abs() < 1e-4 && local.x.abs() < 1e-6,
            "{local}"
        );
        assert!((0.0..=FLUSH_GAP).contains(&gap(&placed)));

        // A bigger box, a smaller cube (what a property spread draws): flush still.
        let mut grown = pair();
        grown[0].shape = grown[0].shape.scaled(1.08);
        grown[1].shape = grown[1].shape.scaled(0.93);
        let placed = place_objects(&grown, 0.75, |_| (0.0, 0.0, 0.0)).unwrap();
        assert!(
            (0.0..=FLUSH_GAP).contains(&gap(&placed)),
            "{}",
            gap(&placed)
        );
    }

    #[test]
    fn a_flush_object_stops_at_a_cups_outside_not_in_its_cavity() {
        // A cup: a base and four walls (a compound), and a small cube given inside it.
        let cup = object(
            "(name: \"cup\", shape: Compound(parts: [
                (shape: Box(size: (0.1, 0.1, 0.01))),
                (shape: Box(size: (0.01, 0.1, 0.08)), pose: (xyz: (0.045, 0.0, 0.04))),
                (shape: Box(size: (0.01, 0.1, 0.08)), pose: (xyz: (-0.045, 0.0, 0.04))),
                (shape: Box(size: (0.1, 0.01, 0.08)), pose: (xyz: (0.0, 0.045, 0.04))),
                (shape: Box(size: (0.1, 0.01, 0.08)), pose: (xyz: (0.0, -0.045, 0.04))),
             ]), pose: (xyz: (0.6, 0.0, 0.0)), mass: 0.1)",
        );
        let cube = object(
            "(name: \"cube\", shape: Box(size: (0.02, 0.02, 0.02)), pose: (xyz: (0.6, 0.01, 0.0)), \
             mass: 0.05, flush_against: Some(\"cup\"))",
        );
        let placed = place_objects(&[cup, cube], 0.75, |_| (0.0, 0.0, 0.0)).unwrap();
        let y = placed[1].pose.translation.y;
        assert!(
            (y - 0.06).abs() < 1e-4,
            "the cube's centre at y {y}, not outside the wall"
        );
    }

    #[test]
    fn a_flush_object_needs_an_earlier_neighbour_and_a_side() {
        let mut specs = pair();
        specs.swap(0, 1);
        let (name, e) = place_objects(&specs, 0.75, |_| (0.0, 0.0, 0.0)).unwrap_err();
        assert_eq!(name, "cube");
        assert!(e.contains("not an object earlier in the file"), "{e}");

        let mut specs = pair();
        specs[1].pose.xyz.1 = 0.0;
        let (_, e) = place_objects(&specs, 0.75, |_| (0.0, 0.0, 0.0)).unwrap_err();
        assert!(e.contains("no side to be flush on"), "{e}");
    }

    #[test]
    fn overlapping_objects_are_found_touching_ones_are_not() {
        let mut specs = pair();
        specs[1].flush_against = None;
        specs[1].pose.xyz.1 = 0.09; // 5 mm into the box
        let placed = place_objects(&specs, 0.75, |_| (0.0, 0.0, 0.0)).unwrap();
        let (i, j, depth) = overlap(&placed).unwrap();
        assert_eq!((i, j), (0, 1));
        assert!((depth - 0.005).abs() < 1e-6, "{depth}");
        specs[1].pose.xyz.1 = 0.0955; // 0.5 mm in: within the tolerance
        let placed = place_objects(&specs, 0.75, |_| (0.0, 0.0, 0.0)).unwrap();
        assert_eq!(overlap(&placed), None);
    }
}
