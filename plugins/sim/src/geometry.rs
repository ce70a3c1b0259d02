//! Geometry queries through parry3d-f64, behind a boundary that speaks nalgebra.
//!
//! parry 0.31 uses glam types (`DVec3`, `DQuat`, `DPose3`); our math is nalgebra
//! (crates.md §5). The conversions live here and nowhere else. A shape is kept as a flat
//! list of convex parts (box, cylinder, sphere, capsule), each with its local pose, so a
//! compound object is simply several parts, and parry's y-axis cylinder is turned to our
//! z-axis convention once, at construction.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rot3, Vec3 as PVec3};
use parry3d_f64::query::Ray;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, Shape};

/// nalgebra vector → parry vector.
pub fn to_pvec(v: &Vector3<f64>) -> PVec3 {
    PVec3::new(v.x, v.y, v.z)
}

/// parry vector → nalgebra vector.
pub fn from_pvec(v: PVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra isometry → parry pose.
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.coords; // (i, j, k, w)
    Pose::from_parts(
        to_pvec(&iso.translation.vector),
        Rot3::from_xyzw(q.x, q.y, q.z, q.w),
    )
}

/// One convex primitive, in its part frame (cylinders and capsules along z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// Box with half extents [m].
    Cuboid { half: Vector3<f64> },
    /// Cylinder along z.
    Cylinder { radius: f64, half_height: f64 },
    /// Sphere.
    Sphere { radius: f64 },
    /// Capsule along z (finger links).
    Capsule { radius: f64, half_height: f64 },
}

enum ParryShape {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Ball(Ball),
    Capsule(Capsule),
}

impl ParryShape {
    fn dyn_shape(&self) -> &dyn Shape {
        match self {
            Self::Cuboid(s) => s,
            Self::Cylinder(s) => s,
            Self::Ball(s) => s,
            Self::Capsule(s) => s,
        }
    }
}

/// A part: primitive and its pose in the body frame, with the parry shape built once.
pub struct Part {
    /// The primitive.
    pub primitive: Primitive,
    /// Pose of the primitive in the body frame.
    pub local: Isometry3<f64>,
    shape: ParryShape,
    /// parry's cylinder/capsule axis is y; this turns y onto our z.
    axis_fix: Isometry3<f64>,
}

impl std::fmt::Debug for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Part")
            .field("primitive", &self.primitive)
            .field("local", &self.local)
            .finish()
    }
}

impl Clone for Part {
    fn clone(&self) -> Self {
        Part::new(self.primitive, self.local)
    }
}

impl Part {
    /// Build a part.
    pub fn new(primitive: Primitive, local: Isometry3<f64>) -> Self {
        let y_to_z = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let (shape, axis_fix) = match primitive {
            Primitive::Cuboid { half } => (
                ParryShape::Cuboid(Cuboid::new(to_pvec(&half))),
                Isometry3::identity(),
            ),
            Primitive::Cylinder {
                radius,
                half_height,
            } => (
                ParryShape::Cylinder(Cylinder::new(half_height, radius)),
                y_to_z,
            ),
            Primitive::Sphere { radius } => {
                (ParryShape::Ball(Ball::new(radius)), Isometry3::identity())
            }
            Primitive::Capsule {
                radius,
                half_height,
            } => (
                ParryShape::Capsule(Capsule::new_y(half_height, radius)),
                y_to_z,
            ),
        };
        Self {
            primitive,
            local,
            shape,
            axis_fix,
        }
    }

    fn world_pose(&self, body: &Isometry3<f64>) -> Pose {
        to_pose(&(body * self.local * self.axis_fix))
    }
}

/// A ray hit: distance along the (unit) direction and the outward surface normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance [m].
    pub distance: f64,
    /// Outward unit normal at the hit, world frame.
    pub normal: Vector3<f64>,
}

/// A contact between two bodies, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Closest/deepest point on body 1.
    pub point1: Point3<f64>,
    /// Closest/deepest point on body 2.
    pub point2: Point3<f64>,
    /// Unit normal pointing from body 1 towards body 2 (outward of body 1).
    pub normal1: Vector3<f64>,
    /// Signed separation (negative: penetration) [m].
    pub distance: f64,
}

/// A rigid body's geometry: its parts.
#[derive(Debug, Clone, Default)]
pub struct Geometry {
    /// The convex parts.
    pub parts: Vec<Part>,
}

impl Geometry {
    /// A single-part geometry.
    pub fn single(primitive: Primitive) -> Self {
        Self {
            parts: vec![Part::new(primitive, Isometry3::identity())],
        }
    }

    /// Nearest hit of a ray from `origin` along unit `dir` within `max_distance`.
    pub fn cast_ray(
        &self,
        body: &Isometry3<f64>,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<RayHit> {
        let ray = Ray::new(to_pvec(&origin.coords), to_pvec(dir));
        let mut best: Option<RayHit> = None;
        for part in &self.parts {
            let pose = part.world_pose(body);
            if let Some(hit) =
                part.shape
                    .dyn_shape()
                    .cast_ray_and_get_normal(&pose, &ray, max_distance, true)
                && best.is_none_or(|b| hit.time_of_impact < b.distance)
            {
                best = Some(RayHit {
                    distance: hit.time_of_impact,
                    normal: from_pvec(hit.normal),
                });
            }
        }
        best
    }

    /// Deepest contact (or closest pair within `prediction`) between this body and another.
    pub fn contact(
        &self,
        body: &Isometry3<f64>,
        other: &Geometry,
        other_body: &Isometry3<f64>,
        prediction: f64,
    ) -> Option<ContactPoint> {
        let mut best: Option<ContactPoint> = None;
        for a in &self.parts {
            let pa = a.world_pose(body);
            for b in &other.parts {
                let pb = b.world_pose(other_body);
                let Ok(Some(c)) = parry3d_f64::query::contact(
                    &pa,
                    a.shape.dyn_shape(),
                    &pb,
                    b.shape.dyn_shape(),
                    prediction,
                ) else {
                    continue;
                };
                if best.is_none_or(|x| c.dist < x.distance) {
                    best = Some(ContactPoint {
                        point1: Point3::from(from_pvec(c.point1)),
                        point2: Point3::from(from_pvec(c.point2)),
                        normal1: from_pvec(c.normal1),
                        distance: c.dist,
                    });
                }
            }
        }
        best
    }

    /// World axis-aligned bounding box (mins, maxs) of the body.
    pub fn aabb(&self, body: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &self.parts {
            let b = p.shape.dyn_shape().compute_aabb(&p.world_pose(body));
            lo = lo.inf(&from_pvec(b.mins));
            hi = hi.sup(&from_pvec(b.maxs));
        }
        (lo, hi)
    }

    /// Lowest world z of the body (from the parts' bounding boxes).
    pub fn min_z(&self, body: &Isometry3<f64>) -> f64 {
        self.parts
            .iter()
            .map(|p| p.shape.dyn_shape().compute_aabb(&p.world_pose(body)).mins.z)
            .fold(f64::INFINITY, f64::min)
    }

    /// Volume [m³], parts assumed disjoint.
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        self.parts
            .iter()
            .map(|p| match p.primitive {
                Primitive::Cuboid { half } => 8.0 * half.x * half.y * half.z,
                Primitive::Cylinder {
                    radius,
                    half_height,
                } => PI * radius * radius * 2.0 * half_height,
                Primitive::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
                Primitive::Capsule {
                    radius,
                    half_height,
                } => PI * radius * radius * 2.0 * half_height + 4.0 / 3.0 * PI * radius.powi(3),
            })
            .sum()
    }

    /// Largest extent of the parts' bounding spheres from the body origin [m].
    pub fn bounding_radius(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| {
                let r = match p.primitive {
                    Primitive::Cuboid { half } => half.norm(),
                    Primitive::Cylinder {
                        radius,
                        half_height,
                    } => (radius * radius + half_height * half_height).sqrt(),
                    Primitive::Sphere { radius } => radius,
                    Primitive::Capsule {
                        radius,
                        half_height,
                    } => radius + half_height,
                };
                p.local.translation.vector.norm() + r
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_a_cylinder_standing_on_z() {
        let g = Geometry::single(Primitive::Cylinder {
            radius: 0.05,
            half_height: 0.1,
        });
        let body = Isometry3::translation(0.0, 0.0, 0.1);
        // Horizontal ray at mid height: hits the side at 0.05 from the axis.
        let hit = g
            .cast_ray(&body, &Point3::new(-0.2, 0.0, 0.1), &Vector3::x(), 1.0)
            .unwrap();
        assert!((hit.distance - 0.15).abs() < 1e-9);
        assert!((hit.normal - (-Vector3::x())).norm() < 1e-9);
        // Above the top (z = 0.2) it misses: the axis really is z.
        assert!(
            g.cast_ray(&body, &Point3::new(-0.2, 0.0, 0.25), &Vector3::x(), 1.0)
                .is_none()
        );
    }

    #[test]
    fn capsule_touching_a_box_reports_penetration() {
        let b = Geometry::single(Primitive::Cuboid {
            half: Vector3::new(0.05, 0.05, 0.05),
        });
        let cap = Geometry::single(Primitive::Capsule {
            radius: 0.01,
            half_height: 0.03,
        });
        let c = cap
            .contact(
                &Isometry3::translation(0.058, 0.0, 0.0),
                &b,
                &Isometry3::identity(),
                0.0,
            )
            .unwrap();
        assert!((c.distance + 0.002).abs() < 1e-9, "{}", c.distance);
        assert!((c.normal1 - (-Vector3::x())).norm() < 1e-9);
    }

    #[test]
    fn min_z_of_a_rotated_box() {
        let g = Geometry::single(Primitive::Cuboid {
            half: Vector3::new(0.1, 0.02, 0.02),
        });
        let up = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.5),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        assert!((g.min_z(&up) - 0.4).abs() < 1e-9);
    }
}
