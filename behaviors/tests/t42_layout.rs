//! The T42 layout the classification leaves use agrees with the simulated hand
//! (`tendon-sim`): every tactile cell's pad position, over the joint ranges.

use nalgebra::{Point3, Vector3};
use tendon_behaviors::classify::kinematics::{Gains, Joints, Mode};
use tendon_behaviors::hands::t42;

#[test]
fn cell_positions_match_the_simulated_t42() {
    let model = tendon_sim::hands::t42::model();
    let g = Gains {
        proximal: 0.0,
        distal_free: 0.0,
        distal_wrap: 0.0,
    };
    let ours = t42::layout(g, g);
    assert_eq!(
        ours.cells(),
        model.fingers.iter().map(|f| f.tactile.len()).sum::<usize>()
    );
    for proximal in [0.0, 0.4, 1.1, 1.9] {
        for distal in [0.0, 0.5, 1.5] {
            let j = Joints {
                proximal,
                distal,
                mode: Mode::Free,
            };
            let mine = ours.cell_positions(&[j, j]);
            let mut k = 0;
            for finger in &model.fingers {
                let frames = finger.link_frames(0.0, &[proximal, distal]);
                for cell in &finger.tactile {
                    let radius = finger.links[cell.link].radius;
                    // The sim's link frame: z along the link, x the inner face's normal.
                    let p = frames[cell.link] * Point3::new(radius, cell.across, cell.along);
                    // The layout's plane: x between the fingers, y away from the palm (the
                    // sim's z).
                    let d = Vector3::new(p.x - mine[k].x, p.y, p.z - mine[k].y).norm();
                    assert!(d < 1e-9, "cell {k} at ({proximal}, {distal}): {d} m apart");
                    k += 1;
                }
            }
        }
    }
}
