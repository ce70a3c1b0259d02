//! The grasp model's verdict on one contact set ([`tendon_sim::grasp::evaluate`]): a
//! three-finger grasp of a 0.4 kg cylinder with a palm contact (16 variables, 6 equalities,
//! 3 friction cones), solved by clarabel from scratch, and certified by the last solution
//! under a slightly changed load (the path most steps of a held object take).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point3, Vector3};
use tendon_sim::grasp::{GraspContact, Load, evaluate};

fn contacts() -> Vec<GraspContact> {
    let finger = |angle: f64| {
        let inward = -Vector3::new(angle.cos(), angle.sin(), 0.0);
        GraspContact {
            point: Point3::from(-inward * 0.033),
            normal: inward,
            squeeze: 8.0,
            reserve: 32.0,
            patch_radius: 0.004,
        }
    };
    let third = 2.0 * std::f64::consts::PI / 3.0;
    let mut c = vec![finger(0.0), finger(third), finger(2.0 * third)];
    c.push(GraspContact {
        point: Point3::new(0.0, 0.0, 0.05),
        normal: -Vector3::z(),
        squeeze: 0.0,
        reserve: f64::INFINITY,
        patch_radius: 0.0,
    });
    c
}

fn load(lift: f64) -> Load {
    Load {
        force: Vector3::new(0.0, 0.0, 0.4 * (9.81 + lift)),
        com: Point3::new(0.0, 0.005, 0.0),
        mass: 0.4,
        gyration: 0.03,
    }
}

fn bench(c: &mut Criterion) {
    let contacts = contacts();
    assert!(evaluate(&contacts, 0.6, &load(0.0), &mut None).holds);
    c.bench_function("grasp_model_solve", |b| {
        b.iter(|| black_box(evaluate(&contacts, 0.6, &load(0.0), &mut None)))
    });
    let mut certificate = None;
    evaluate(&contacts, 0.6, &load(0.0), &mut certificate);
    let mut lift = 0.0;
    c.bench_function("grasp_model_certified", |b| {
        b.iter(|| {
            // Alternate between two loads so every call corrects the last solution.
            lift = 0.5 - lift;
            let e = evaluate(&contacts, 0.6, &load(lift), &mut certificate);
            debug_assert_eq!(e.solves, 0);
            black_box(e)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
