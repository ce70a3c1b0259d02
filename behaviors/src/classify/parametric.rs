//! 002's parametric scheme end to end (Fig. 11): from one calibrated grasp record to the
//! grasp's type, stability, polygon, aperture and stiffness metric, with no model of the
//! object.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::contacts::{GraspType, contact_count, most_contacts, stiffness_metric};
use super::features::{Instants, STALL_THRESHOLD, instants};
use super::kinematics::{HandLayout, Joints, Thresholds, estimate_joints};
use super::polygon::GraspPolygon;
use super::record::GraspRecord;

/// The constants the scheme needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParametricConfig {
    pub thresholds: Thresholds,
    /// T_Stall (rad).
    pub stall: f64,
}

impl ParametricConfig {
    /// 002's stall threshold with `thresholds`.
    pub fn new(thresholds: Thresholds) -> Self {
        Self {
            thresholds,
            stall: STALL_THRESHOLD,
        }
    }
}

/// What one grasp says of its object.
#[derive(Debug, Clone, PartialEq)]
pub struct ParametricEstimate {
    pub instants: Instants,
    /// The first sample of most contacts, at or before t2.
    pub grasp_instant: usize,
    /// SC at the grasp instant.
    pub contacts: usize,
    pub grasp_type: GraspType,
    /// G_S.
    pub stability: f64,
    /// Every finger's estimated joints at the grasp instant.
    pub joints: Vec<Joints>,
    /// The convex hull of the cells in contact at the grasp instant.
    pub polygon: Option<GraspPolygon>,
    /// The polygon's width along the axis from the first finger's base to the second's,
    /// when cells on at least two fingers touch (m).
    pub aperture: Option<f64>,
    /// S_M (N per contact).
    pub stiffness: f64,
}

/// Runs the scheme on `record` (cell readings in newtons); `None` for an empty record.
pub fn estimate(
    record: &GraspRecord,
    hand: &HandLayout,
    config: &ParametricConfig,
) -> Option<ParametricEstimate> {
    let at = instants(record, config.stall)?;
    let contact = config.thresholds.contact;
    let (grasp_instant, contacts) = most_contacts(record, contact, at.t2);
    let cells = record.cells(grasp_instant);
    let grasp_type = GraspType::of(cells, hand, contact);
    let track = estimate_joints(record, hand, &config.thresholds);
    let joints = track.at(grasp_instant).to_vec();
    let positions = hand.cell_positions(&joints);
    let touching: Vec<_> = positions
        .iter()
        .zip(cells)
        .filter(|&(_, &f)| f > contact)
        .map(|(p, _)| *p)
        .collect();
    let polygon = GraspPolygon::hull(&touching);
    let fingers_touching = (0..hand.fingers.len())
        .filter(|&f| {
            let first = hand.first_cell(f);
            contact_count(&cells[first..first + hand.fingers[f].cells()], contact) > 0
        })
        .count();
    let aperture = match (&polygon, hand.fingers.as_slice()) {
        (Some(p), [a, b, ..]) if fingers_touching >= 2 => {
            let axis: Vector2<f64> = (b.base - a.base)
                .try_normalize(1e-12)
                .unwrap_or_else(Vector2::x);
            Some(p.width_along(axis))
        }
        _ => None,
    };
    Some(ParametricEstimate {
        instants: at,
        grasp_instant,
        contacts,
        grasp_type,
        stability: grasp_type.stability(contacts),
        joints,
        polygon,
        aperture,
        stiffness: stiffness_metric(record, at, contact),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::kinematics::{Gains, test_hand};
    use crate::classify::record::RecordLayout;

    /// Two straight fingers 8 cm apart whose proximal joints close 0.5 rad per actuator
    /// radian; a 4 cm wide object centred between them.
    fn hand() -> HandLayout {
        test_hand(
            0.0,
            &[0.02, 0.04],
            &[0.02],
            Gains {
                proximal: 0.5,
                distal_free: 0.0,
                distal_wrap: 0.8,
            },
        )
    }

    #[test]
    fn a_symmetric_proximal_grasp_measures_the_object_between_the_pads() {
        let h = hand();
        // The fingers close freely until the proximal cells 4 cm out reach x = ±0.02:
        // 0.04 · sin θ = 0.02, θ = 30°, an actuator position of θ / 0.5. After that the
        // actuator keeps being commanded but stalls, and those cells press; the inner ones,
        // on a link leaning in, stay clear of the object.
        let theta: f64 = (0.5f64).asin();
        let contact_at = theta / 0.5;
        let mut r = GraspRecord::new(
            0.01,
            RecordLayout {
                actuators: 2,
                cells: 6,
            },
        );
        for t in 0..=60 {
            let target = (0.05 * t as f64).min(2.0);
            let actual = target.min(contact_at);
            let f = if target >= contact_at {
                0.1 + 0.02 * (target - contact_at) * 100.0
            } else {
                0.0
            };
            r.push(
                &[target, target],
                &[actual, actual],
                &[0.0, f, 0.0, 0.0, f, 0.0],
            )
            .unwrap();
        }
        let config = ParametricConfig::new(Thresholds {
            contact: 0.05,
            proximal: 0.1,
            distal: 0.1,
        });
        let e = estimate(&r, &h, &config).unwrap();
        assert_eq!(e.grasp_type, GraspType::Proximal);
        assert_eq!(e.contacts, 2);
        assert!((e.stability - 2.4).abs() < 1e-12);
        assert!(e.instants.stalled && e.instants.t1 > e.grasp_instant);
        // The polygon is the segment between the touching cells: 4 cm.
        let aperture = e.aperture.unwrap();
        assert!((aperture - 0.04).abs() < 0.002, "{aperture}");
        assert!(e.stiffness > 0.0);
    }
}
