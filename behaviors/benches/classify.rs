//! 002's single-grasp computations: features (t1, t2 and the 36 values) and the parametric
//! scheme over a 3250-sample record (002: < 30 ms in Matlab for the kinematics alone); one
//! classification by 10 and by 100 trees; growing a 100-tree forest; and the collaboration
//! step, retraining without ruled-out classes and classifying again (002: < 65 ms), and
//! the same by forests grown in advance for every set an aperture can rule out.
//!
//! The record and the training rows are synthetic (a scripted close and Gaussian class
//! clusters): these figures measure cost, which does not depend on what the numbers mean.
//!
//! `cargo bench -p tendon-behaviors --bench classify`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_behaviors::classify::collaboration::SizeRange;
use tendon_behaviors::classify::dataset::Dataset;
use tendon_behaviors::classify::features::{FeatureLayout, STALL_THRESHOLD, features, instants};
use tendon_behaviors::classify::forest::{Forest, ForestConfig};
use tendon_behaviors::classify::kinematics::{Gains, Thresholds};
use tendon_behaviors::classify::model::{ClassInfo, Classifier, ClassifierModel};
use tendon_behaviors::classify::parametric::{ParametricConfig, estimate};
use tendon_behaviors::classify::record::{CellCalibration, GraspRecord, RecordLayout};
use tendon_behaviors::hands::t42;

const LAYOUT: RecordLayout = RecordLayout {
    actuators: 2,
    cells: 16,
};

/// 3250 samples (3.25 s at 1 kHz): the actuators ramp to 270° and stall at 60 % of it;
/// the cells load up from there, proximal cells first.
fn record() -> GraspRecord {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut r = GraspRecord::new(0.001, LAYOUT);
    let stroke = 270f64.to_radians();
    for t in 0..3250 {
        let target = stroke * t as f64 / 3249.0;
        let actual = target.min(0.6 * stroke);
        let load = (target - 0.6 * stroke).max(0.0);
        let cells: Vec<f64> = (0..16)
            .map(|c| {
                100.0 + 400.0 * load * (1.0 - (c % 8) as f64 / 10.0) + rng.random_range(-1.0..1.0)
            })
            .collect();
        r.push(&[target, target], &[actual, actual], &cells)
            .unwrap();
    }
    r
}

/// 12 classes × 20 grasps of 36 features, Gaussian about a random centre per class.
fn rows() -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let centres: Vec<Vec<f64>> = (0..12)
        .map(|_| (0..36).map(|_| rng.random_range(0.0..10.0)).collect())
        .collect();
    let mut rows = Vec::new();
    let mut labels = Vec::new();
    for (class, centre) in centres.iter().enumerate() {
        for _ in 0..20 {
            rows.push(
                centre
                    .iter()
                    .map(|&m| m + rng.random_range(-3.0..3.0))
                    .collect(),
            );
            labels.push(class);
        }
    }
    (rows, labels)
}

fn bench(c: &mut Criterion) {
    let raw = record();
    c.bench_function("features/3250-sample record", |b| {
        b.iter(|| {
            let at = instants(black_box(&raw), STALL_THRESHOLD).unwrap();
            features(&raw, at)
        })
    });
    let gains = Gains {
        proximal: 0.45,
        distal_free: 0.03,
        distal_wrap: 0.6,
    };
    let hand = t42::layout(gains, gains);
    let calibration = vec![
        CellCalibration {
            offset: 100.0,
            scale: 0.01
        };
        16
    ];
    let config = ParametricConfig::new(Thresholds {
        contact: 0.1,
        proximal: 0.3,
        distal: 0.3,
    });
    c.bench_function(
        "parametric/3250-sample record (calibration included)",
        |b| b.iter(|| estimate(&black_box(&raw).calibrated(&calibration), &hand, &config).unwrap()),
    );

    let (rows, labels) = rows();
    let data = Dataset::new(&rows, &labels, 12).unwrap();
    let query = rows[5].clone();
    for trees in [10, 100] {
        let forest = Forest::train(&data, &ForestConfig::new(trees, 3)).forest;
        let mut votes = vec![0; 12];
        c.bench_function(&format!("forest/classify, {trees} trees"), |b| {
            b.iter(|| forest.votes_into(black_box(&query), &mut votes))
        });
    }
    c.bench_function("forest/grow 100 trees on 240 grasps", |b| {
        b.iter(|| Forest::train(black_box(&data), &ForestConfig::new(100, 4)))
    });

    // Class 0 is 5 cm wide, the rest 9 cm: an aperture of 9 cm rules out the forest's
    // choice for a class-0 grasp, so the collaboration step retrains on 11 classes and classifies again.
    let classes: Vec<ClassInfo> = (0..12)
        .map(|k| {
            let w = if k == 0 { 0.05 } else { 0.09 };
            ClassInfo {
                name: format!("object {k}"),
                size: Some(SizeRange { min: w, max: w }),
                round: None,
            }
        })
        .collect();
    for trees in [10, 100] {
        let model = ClassifierModel::train(
            FeatureLayout::new(LAYOUT),
            classes.clone(),
            ForestConfig::new(trees, 5),
            0.01,
            rows.clone(),
            labels.clone(),
        )
        .unwrap();
        let row = rows[0].clone();
        assert!(
            model
                .decide_by_retraining(&row, Some(0.09))
                .unwrap()
                .rejected
                .is_some()
        );
        c.bench_function(
            &format!("collaboration/retrain and reclassify, {trees} trees"),
            |b| b.iter(|| model.decide_by_retraining(black_box(&row), Some(0.09))),
        );
        let classifier = Classifier::new(model);
        c.bench_function(
            &format!("collaboration/reclassify by a forest grown in advance, {trees} trees"),
            |b| b.iter(|| classifier.decide(black_box(&row), Some(0.09))),
        );
        if trees == 100 {
            c.bench_function(
                "collaboration/grow the forests in advance, 100 trees",
                |b| b.iter(|| Classifier::new(black_box(classifier.model.clone()))),
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
