//! The grasp polygon (002 §5.3.3, §5.3.5): the convex hull of the cells in contact at the
//! most stable instant, its width (the grasp aperture, an estimate of the object's size)
//! and, for a round class, the object's centre in the hand.
//!
//! The hull is Andrew's monotone chain, written here: a few lines, where a geometry crate
//! (parry2d, geo) would add a large dependency for one function.

use nalgebra::{Point2, Vector2};

/// A convex polygon, counter-clockwise, no three vertices collinear. It may degenerate to
/// a segment (two vertices) or a point when the contacts do.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPolygon {
    pub vertices: Vec<Point2<f64>>,
}

impl GraspPolygon {
    /// The convex hull of `points` (`None` if there are none).
    pub fn hull(points: &[Point2<f64>]) -> Option<Self> {
        if points.is_empty() {
            return None;
        }
        let mut p = points.to_vec();
        p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        p.dedup();
        if p.len() < 3 {
            return Some(Self { vertices: p });
        }
        let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| {
            (a - o).x * (b - o).y - (a - o).y * (b - o).x
        };
        let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
        for pass in [&p[..], &p.iter().rev().copied().collect::<Vec<_>>()[..]] {
            let start = hull.len();
            for &q in pass {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
                {
                    hull.pop();
                }
                hull.push(q);
            }
            hull.pop();
        }
        Some(Self { vertices: hull })
    }

    /// The polygon's extent along `axis` (a unit vector; 002's aperture is the width across
    /// the fingers, along the axis joining their bases) (m).
    pub fn width_along(&self, axis: Vector2<f64>) -> f64 {
        let (lo, hi) = self
            .vertices
            .iter()
            .map(|v| v.coords.dot(&axis))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            });
        hi - lo
    }

    /// The area centroid; for a segment or a point, the mean of the vertices.
    pub fn centroid(&self) -> Point2<f64> {
        let v = &self.vertices;
        let mut area = 0.0;
        let mut c = Vector2::zeros();
        for k in 0..v.len() {
            let (a, b) = (v[k], v[(k + 1) % v.len()]);
            let w = a.x * b.y - b.x * a.y;
            area += w;
            c += w * (a.coords + b.coords);
        }
        if area.abs() < 1e-15 {
            let mean = v.iter().map(|p| p.coords).sum::<Vector2<f64>>() / v.len() as f64;
            return Point2::from(mean);
        }
        Point2::from(c / (3.0 * area))
    }
}

/// Pose in hand of a round object (002 §5.3.5): the class's circular cross-section, placed
/// with its centre on the grasp polygon's centroid. Only round classes have one answer;
/// a box could sit many ways against the same contacts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundPose {
    pub centre: Point2<f64>,
    pub radius: f64,
}

impl RoundPose {
    /// The pose of a round object of `diameter` held with `polygon`.
    pub fn of(polygon: &GraspPolygon, diameter: f64) -> Self {
        Self {
            centre: polygon.centroid(),
            radius: diameter / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    #[test]
    fn the_hull_drops_inner_and_collinear_points() {
        let pts = [
            p(0.0, 0.0),
            p(2.0, 0.0),
            p(1.0, 0.0),
            p(2.0, 1.0),
            p(0.0, 1.0),
            p(1.0, 0.5),
            p(0.0, 0.0),
        ];
        let h = GraspPolygon::hull(&pts).unwrap();
        assert_eq!(
            h.vertices,
            vec![p(0.0, 0.0), p(2.0, 0.0), p(2.0, 1.0), p(0.0, 1.0)]
        );
        assert!((h.width_along(Vector2::x()) - 2.0).abs() < 1e-12);
        assert!((h.centroid() - p(1.0, 0.5)).norm() < 1e-12);
        assert_eq!(GraspPolygon::hull(&[]), None);
    }

    #[test]
    fn degenerate_contacts_give_a_segment_and_its_midpoint() {
        let h = GraspPolygon::hull(&[p(-0.03, 0.05), p(0.03, 0.05), p(-0.03, 0.05)]).unwrap();
        assert_eq!(h.vertices.len(), 2);
        assert!((h.width_along(Vector2::x()) - 0.06).abs() < 1e-12);
        let pose = RoundPose::of(&h, 0.075);
        assert!((pose.centre - p(0.0, 0.05)).norm() < 1e-12);
        assert_eq!(pose.radius, 0.0375);
    }

    #[test]
    fn the_centroid_of_a_triangle_is_the_mean_of_its_corners() {
        let h = GraspPolygon::hull(&[p(0.0, 0.0), p(3.0, 0.0), p(0.0, 3.0)]).unwrap();
        assert!((h.centroid() - p(1.0, 1.0)).norm() < 1e-12);
    }
}
