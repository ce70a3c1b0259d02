//! 002's classification experiments on the simulated rig ([`super::t42_rig`]): Table 4
//! (model sets 1 and 2, everyday objects in constrained and free orientations), Table 5
//! (other classifiers: LDA and the network written in `tendon_behaviors::classify`, naive
//! Bayes and SVM from smartcore) and Table 6 (fewer sensors, chosen by out-of-bag
//! permutation importance).
//!
//! Each object is grasped `grasps` times (002: 20), each grasp placed by its own seed:
//! 1–20 mm clear of the palm, ±5 mm to one side, turned uniformly within ±45° (constrained,
//! and the model sets, for which 002 gives no range) or ±180° (free); the everyday set
//! adds 7 empty grasps as its own class, as 002 did. The objects' shapes and stiffnesses are
//! the world files' (002 Tables 1–3); nothing else about an object matters to this rig.
//! Features are 002's 36 (raw cells at t1 and t2); the forest has 100 trees and is scored
//! by stratified 10-fold cross-validation, every grasp predicted once by a forest that did
//! not see it.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use smartcore::linalg::basic::matrix::DenseMatrix;
use smartcore::naive_bayes::gaussian::{GaussianNB, GaussianNBParameters};
use smartcore::svm::Kernels;
use smartcore::svm::svc::{MultiClassSVC, SVCParameters};
use tendon_behaviors::classify::argmax;
use tendon_behaviors::classify::dataset::Dataset;
use tendon_behaviors::classify::features::{FeatureLayout, STALL_THRESHOLD, features, instants};
use tendon_behaviors::classify::forest::{Forest, ForestConfig};
use tendon_behaviors::classify::lda::Lda;
use tendon_behaviors::classify::mlp::{Mlp, MlpConfig};
use tendon_behaviors::classify::standardise::Standardiser;
use tendon_behaviors::classify::validation::{cross_validate, split, stratified_folds};
use tendon_sim::world_file::load_world;

use super::t42_rig::{Placement, grasp};
use super::wilson;

/// Empty grasps in the everyday set (002: seven).
const EMPTY_GRASPS: usize = 7;
/// Trees of the forest (002: 100 for accuracy).
const TREES: usize = 100;

/// One of Table 4's experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ObjectSet {
    Model1,
    Model2,
    EverydayConstrained,
    EverydayFree,
}

impl ObjectSet {
    pub const ALL: [Self; 4] = [
        Self::Model1,
        Self::Model2,
        Self::EverydayConstrained,
        Self::EverydayFree,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Model1 => "model set 1 (size & shape)",
            Self::Model2 => "model set 2 (shape & stiffness)",
            Self::EverydayConstrained => "everyday, constrained (±45°)",
            Self::EverydayFree => "everyday, free (±180°)",
        }
    }

    /// 002 Table 4's accuracy.
    fn paper(self) -> f64 {
        match self {
            Self::Model1 => 0.9357,
            Self::Model2 => 0.9301,
            Self::EverydayConstrained => 1.0,
            Self::EverydayFree => 0.9432,
        }
    }

    fn world(self) -> &'static str {
        match self {
            Self::Model1 | Self::Model2 => "trees/worlds/model-sets-002.ron",
            _ => "trees/worlds/ycb-everyday-002.ron",
        }
    }

    fn includes(self, name: &str) -> bool {
        match self {
            Self::Model1 => name.starts_with("set1_"),
            Self::Model2 => name.starts_with("set2_"),
            _ => true,
        }
    }

    fn max_yaw(self) -> f64 {
        if self == Self::EverydayFree {
            std::f64::consts::PI
        } else {
            std::f64::consts::FRAC_PI_4
        }
    }

    fn has_empty(self) -> bool {
        matches!(self, Self::EverydayConstrained | Self::EverydayFree)
    }
}

/// The grasps of one object set: features, labels and class names.
pub struct Grasps {
    pub data: Dataset,
    pub classes: Vec<String>,
}

/// Grasps every object of `set` `grasps` times (and the empty hand), seeds from
/// `first_seed` in order, one per grasp.
pub fn collect(
    root: &Path,
    set: ObjectSet,
    grasps: usize,
    first_seed: u64,
) -> Result<Grasps, String> {
    let world = load_world(&root.join(set.world())).map_err(|e| e.to_string())?;
    let objects: Vec<_> = world
        .objects
        .iter()
        .filter(|o| set.includes(&o.name))
        .collect();
    let mut classes: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
    // Every grasp's placement and seed first, in order; then the grasps, on every core.
    let mut jobs: Vec<(Option<Placement>, u64, usize)> = Vec::new();
    let mut seed = first_seed;
    for (label, o) in objects.iter().enumerate() {
        for _ in 0..grasps {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let max_yaw = set.max_yaw();
            let placement = Placement {
                shape: o.shape.clone(),
                stiffness: o.stiffness,
                gap: rng.random_range(0.001..0.02),
                offset: rng.random_range(-0.005..0.005),
                yaw: rng.random_range(-max_yaw..max_yaw),
            };
            jobs.push((Some(placement), seed, label));
            seed += 1;
        }
    }
    if set.has_empty() {
        classes.push("empty".into());
        for _ in 0..EMPTY_GRASPS {
            jobs.push((None, seed, classes.len() - 1));
            seed += 1;
        }
    }
    let rows = grasp_features(&jobs)?;
    let labels: Vec<usize> = jobs.iter().map(|j| j.2).collect();
    let data = Dataset::new(&rows, &labels, classes.len()).map_err(|e| e.to_string())?;
    Ok(Grasps { data, classes })
}

/// The features of each job's grasp, in the jobs' order, the grasps shared among the
/// machine's cores (each grasp depends on its own seed alone, so the split changes nothing).
fn grasp_features(jobs: &[(Option<Placement>, u64, usize)]) -> Result<Vec<Vec<f64>>, String> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len().max(1));
    let chunk = jobs.len().div_ceil(workers).max(1);
    let parts: Vec<Result<Vec<Vec<f64>>, String>> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| {
                s.spawn(move || {
                    part.iter()
                        .map(|(placement, seed, _)| {
                            let g = grasp(placement.as_ref(), *seed);
                            let at =
                                instants(&g.record, STALL_THRESHOLD).ok_or("an empty record")?;
                            Ok(features(&g.record, at))
                        })
                        .collect()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a grasp thread panicked"))
            .collect()
    });
    let mut rows = Vec::with_capacity(jobs.len());
    for p in parts {
        rows.extend(p?);
    }
    Ok(rows)
}

/// The predictions for `test`'s rows of a forest of `trees` trees grown on `train`.
fn forest_predictions(train: &Dataset, test: &Dataset, trees: usize, seed: u64) -> Vec<usize> {
    let forest = Forest::train(train, &ForestConfig::new(trees, seed)).forest;
    (0..test.len())
        .map(|i| forest.predict(test.row(i)).0)
        .collect()
}

/// One row of Table 4.
#[derive(Debug, Clone, Serialize)]
pub struct Accuracy {
    pub set: ObjectSet,
    pub name: &'static str,
    pub classes: usize,
    pub grasps: usize,
    pub correct: usize,
    pub accuracy: f64,
    pub interval: (f64, f64),
    pub paper: f64,
    /// Per class: its name and how many of its grasps were classified correctly.
    pub per_class: Vec<(String, usize, usize)>,
}

/// Table 4.
#[derive(Debug, Clone, Serialize)]
pub struct Table4 {
    pub first_seed: u64,
    pub grasps_per_object: usize,
    pub rows: Vec<Accuracy>,
}

/// Runs Table 4 on seeds from `first_seed`.
pub fn table4(root: &Path, grasps: usize, first_seed: u64) -> Result<Table4, String> {
    let mut rows = Vec::new();
    let mut seed = first_seed;
    for set in ObjectSet::ALL {
        let g = collect(root, set, grasps, seed)?;
        seed += g.data.len() as u64;
        let folds = stratified_folds(g.data.labels(), 10, seed);
        let mut per_class: Vec<(String, usize, usize)> =
            g.classes.iter().map(|c| (c.clone(), 0, 0)).collect();
        let mut fold = 0u64;
        let (correct, n) = cross_validate(&g.data, &folds, |train, test| {
            fold += 1;
            let p = forest_predictions(train, test, TREES, seed + fold);
            for (i, &c) in p.iter().enumerate() {
                let truth = test.label(i);
                per_class[truth].2 += 1;
                per_class[truth].1 += usize::from(c == truth);
            }
            p
        });
        rows.push(Accuracy {
            set,
            name: set.name(),
            classes: g.classes.len(),
            grasps: n,
            correct,
            accuracy: correct as f64 / n as f64,
            interval: wilson(correct, n),
            paper: set.paper(),
            per_class,
        });
    }
    Ok(Table4 {
        first_seed,
        grasps_per_object: grasps,
        rows,
    })
}

/// One row of Table 6.
#[derive(Debug, Clone, Serialize)]
pub struct SensorRow {
    pub cells: usize,
    pub correct: usize,
    pub grasps: usize,
    pub accuracy: f64,
    pub interval: (f64, f64),
    pub paper: f64,
    /// How often each cell (1–16) was among those kept, over the folds.
    pub chosen: Vec<usize>,
}

/// Table 6: fewer cells, on the everyday objects in free orientations.
#[derive(Debug, Clone, Serialize)]
pub struct Table6 {
    pub first_seed: u64,
    pub rows: Vec<SensorRow>,
}

/// 002 Table 6: cells kept and accuracy.
const PAPER_SENSORS: [(usize, f64); 4] = [(16, 0.943), (8, 0.958), (6, 0.931), (4, 0.947)];

/// Runs Table 6 on seeds from `first_seed`: in each fold the cells are ranked by the
/// permutation importance of a forest grown on that fold's training grasps only, and the
/// forest retrained on the actuator positions and the best `k` cells.
pub fn table6(root: &Path, grasps: usize, first_seed: u64) -> Result<Table6, String> {
    let g = collect(root, ObjectSet::EverydayFree, grasps, first_seed)?;
    let seed = first_seed + g.data.len() as u64;
    let layout = FeatureLayout::new(tendon_behaviors::classify::record::RecordLayout {
        actuators: 2,
        cells: 16,
    });
    let folds = stratified_folds(g.data.labels(), 10, seed);
    let mut rows: Vec<SensorRow> = PAPER_SENSORS
        .iter()
        .map(|&(cells, paper)| SensorRow {
            cells,
            correct: 0,
            grasps: 0,
            accuracy: 0.0,
            interval: (0.0, 1.0),
            paper,
            chosen: vec![0; 16],
        })
        .collect();
    for fold in 0..folds.len() {
        let (train, test) = split(&g.data, &folds, fold);
        let trained = Forest::train(&train, &ForestConfig::new(TREES, seed + fold as u64));
        let importance = trained.permutation_importance(&train, seed + fold as u64);
        let ranked = layout.rank_cells(&importance.normalised);
        for row in &mut rows {
            let keep = &ranked[..row.cells];
            for &c in keep {
                row.chosen[c] += 1;
            }
            let columns = layout.columns_with_cells(keep);
            let (tr, te) = (
                train.select_features(&columns),
                test.select_features(&columns),
            );
            let p = forest_predictions(&tr, &te, TREES, seed + 100 + fold as u64);
            row.correct += p.iter().zip(te.labels()).filter(|(a, b)| a == b).count();
            row.grasps += te.len();
        }
    }
    for row in &mut rows {
        row.accuracy = row.correct as f64 / row.grasps as f64;
        row.interval = wilson(row.correct, row.grasps);
    }
    Ok(Table6 { first_seed, rows })
}

/// One row of Table 5.
#[derive(Debug, Clone, Serialize)]
pub struct ClassifierRow {
    pub classifier: String,
    pub correct: usize,
    pub grasps: usize,
    pub accuracy: f64,
    pub interval: (f64, f64),
    pub paper: f64,
}

/// Table 5: classifiers compared on the everyday objects in constrained orientations.
#[derive(Debug, Clone, Serialize)]
pub struct Table5 {
    pub first_seed: u64,
    pub rows: Vec<ClassifierRow>,
    /// The SVM settings tried; its row is the best of them, as 002 reported its best kernel.
    pub svm_settings: Vec<(String, f64)>,
}

/// A baseline: trains on its first argument, predicts the second's rows.
type Baseline<'a> = Box<dyn FnMut(&Dataset, &Dataset) -> Vec<usize> + 'a>;

fn smartcore_rows(d: &Dataset, scaling: &Standardiser) -> DenseMatrix<f64> {
    let rows: Vec<Vec<f64>> = (0..d.len())
        .map(|i| scaling.row(d.row(i)).iter().copied().collect())
        .collect();
    DenseMatrix::from_2d_vec(&rows).expect("rows of one length")
}

fn naive_bayes(train: &Dataset, test: &Dataset) -> Vec<usize> {
    let scaling = Standardiser::fit(train);
    let y: Vec<u32> = train.labels().iter().map(|&c| c as u32).collect();
    let model = GaussianNB::fit(
        &smartcore_rows(train, &scaling),
        &y,
        GaussianNBParameters::default(),
    )
    .expect("naive Bayes fits");
    let p: Vec<u32> = model
        .predict(&smartcore_rows(test, &scaling))
        .expect("naive Bayes predicts");
    p.into_iter().map(|c| c as usize).collect()
}

/// An SVM, one against one over every pair of classes: smartcore's SVC on each pair, then a
/// vote with ties to the lower class. (smartcore's multi-class SVC over all classes counts
/// votes in a hash map and breaks ties in its iteration order, so its results change from
/// run to run; on two classes it casts one vote.)
fn svm(train: &Dataset, test: &Dataset, rbf: bool, c: f64) -> Vec<usize> {
    let scaling = Standardiser::fit(train);
    let test_x = smartcore_rows(test, &scaling);
    let kernel = if rbf {
        Kernels::rbf().with_gamma(1.0 / train.features() as f64)
    } else {
        Kernels::linear()
    };
    let present: Vec<usize> = (0..train.classes())
        .filter(|&k| train.labels().contains(&k))
        .collect();
    let mut votes = vec![vec![0usize; train.classes()]; test.len()];
    for (a, &i) in present.iter().enumerate() {
        for &j in &present[a + 1..] {
            let rows: Vec<usize> = (0..train.len())
                .filter(|&r| [i, j].contains(&train.label(r)))
                .collect();
            // smartcore 0.7's solver reads only the first n values of each row, n the rows
            // it is given (`take(n)` in `Optimizer`); fewer rows than features would truncate
            // them. Every row repeated k times with C/k is the same soft-margin problem.
            let k = train.features().div_ceil(rows.len()).max(1);
            let repeated: Vec<usize> = rows
                .iter()
                .flat_map(|&r| std::iter::repeat_n(r, k))
                .collect();
            let pair = train.subset(&repeated);
            let params = SVCParameters::default()
                .with_c(c / k as f64)
                .with_kernel(kernel.clone())
                .with_seed(Some(1));
            let x = smartcore_rows(&pair, &scaling);
            let y: Vec<i32> = pair.labels().iter().map(|&l| l as i32).collect();
            // Two classes: one binary machine, one vote, no tie.
            let model = MultiClassSVC::fit(&x, &y, &params).expect("the SVM fits");
            let predicted: Vec<f64> = model.predict(&test_x).expect("the SVM predicts");
            for (v, p) in votes.iter_mut().zip(predicted) {
                v[if p.round() as usize == j { j } else { i }] += 1;
            }
        }
    }
    votes.iter().map(|v| argmax(v)).collect()
}

/// 002 Table 5's classifiers and accuracies.
const PAPER_CLASSIFIERS: [(&str, f64); 6] = [
    ("LDA", 0.8974),
    ("naive Bayes", 0.9041),
    ("neural network (15 hidden)", 0.9565),
    ("SVM (best kernel)", 0.9230),
    ("random forest, 10 trees", 0.9804),
    ("random forest, 100 trees", 1.0),
];

/// Runs Table 5 on seeds from `first_seed`: every classifier on the same folds.
pub fn table5(root: &Path, grasps: usize, first_seed: u64) -> Result<Table5, String> {
    let g = collect(root, ObjectSet::EverydayConstrained, grasps, first_seed)?;
    let seed = first_seed + g.data.len() as u64;
    let folds = stratified_folds(g.data.labels(), 10, seed);
    let score =
        |f: &mut dyn FnMut(&Dataset, &Dataset) -> Vec<usize>| cross_validate(&g.data, &folds, f);
    let mut svm_settings = Vec::new();
    let mut best_svm = (0, 0);
    for rbf in [false, true] {
        for c in [1.0, 10.0, 100.0] {
            let (ok, n) = score(&mut |tr: &Dataset, te: &Dataset| svm(tr, te, rbf, c));
            svm_settings.push((
                format!("{} C={c}", if rbf { "RBF" } else { "linear" }),
                ok as f64 / n as f64,
            ));
            if ok > best_svm.0 {
                best_svm = (ok, n);
            }
        }
    }
    let mut baselines: Vec<Baseline<'_>> = vec![
        Box::new(|tr: &Dataset, te: &Dataset| {
            let m = Lda::fit(tr);
            (0..te.len()).map(|i| m.predict(te.row(i))).collect()
        }),
        Box::new(naive_bayes),
        Box::new(|tr: &Dataset, te: &Dataset| {
            let m = Mlp::fit(tr, &MlpConfig::default());
            (0..te.len()).map(|i| m.predict(te.row(i))).collect()
        }),
    ];
    let mut results: Vec<(usize, usize)> =
        baselines.iter_mut().map(|b| score(b.as_mut())).collect();
    results.push(best_svm);
    for trees in [10, 100] {
        results.push(score(&mut |tr: &Dataset, te: &Dataset| {
            forest_predictions(tr, te, trees, seed)
        }));
    }
    let rows = PAPER_CLASSIFIERS
        .iter()
        .zip(results)
        .map(|(&(name, paper), (correct, n))| ClassifierRow {
            classifier: name.into(),
            correct,
            grasps: n,
            accuracy: correct as f64 / n as f64,
            interval: wilson(correct, n),
            paper,
        })
        .collect();
    Ok(Table5 {
        first_seed,
        rows,
        svm_settings,
    })
}

/// An accuracy, its interval and 002's, as the tables print them.
fn rate(accuracy: f64, interval: (f64, f64), paper: f64) -> String {
    format!(
        "{:>8.1}% {:>8.1}–{:<5.1}%  {:>6.1}%",
        100.0 * accuracy,
        100.0 * interval.0,
        100.0 * interval.1,
        100.0 * paper
    )
}

pub fn print_table5(t: &Table5) {
    println!(
        "002 Table 5, simulated T42: everyday objects, constrained orientations (seeds from {})",
        t.first_seed
    );
    println!(
        "{:<28} {:>9} {:>17} {:>8}",
        "classifier", "accuracy", "95% interval", "002"
    );
    for r in &t.rows {
        println!(
            "{:<28} {}",
            r.classifier,
            rate(r.accuracy, r.interval, r.paper)
        );
    }
    let tried: Vec<String> = t
        .svm_settings
        .iter()
        .map(|(s, a)| format!("{s} {:.1}%", 100.0 * a))
        .collect();
    println!(
        "SVM settings tried (the row is the best, as 002 reported its best): {}",
        tried.join(", ")
    );
}

pub fn print_table4(t: &Table4) {
    println!(
        "002 Table 4, simulated T42 ({} grasps per object, seeds from {})",
        t.grasps_per_object, t.first_seed
    );
    println!(
        "{:<34} {:>7} {:>9} {:>17} {:>8}",
        "objects", "classes", "accuracy", "95% interval", "002"
    );
    for r in &t.rows {
        println!(
            "{:<34} {:>7} {}",
            r.name,
            r.classes,
            rate(r.accuracy, r.interval, r.paper)
        );
        let wrong: Vec<String> = r
            .per_class
            .iter()
            .filter(|(_, ok, n)| ok < n)
            .map(|(c, ok, n)| format!("{c} {ok}/{n}"))
            .collect();
        if !wrong.is_empty() {
            println!("    missed: {}", wrong.join(", "));
        }
    }
}

pub fn print_table6(t: &Table6) {
    println!(
        "002 Table 6, simulated T42: everyday objects, free orientations (seeds from {})",
        t.first_seed
    );
    println!(
        "{:>5} {:>9} {:>17} {:>8}   cells kept most often (1–8 left, 9–16 right)",
        "cells", "accuracy", "95% interval", "002"
    );
    for r in &t.rows {
        let mut order: Vec<usize> = (0..16).collect();
        order.sort_by(|&a, &b| r.chosen[b].cmp(&r.chosen[a]).then(a.cmp(&b)));
        let top: Vec<String> = order[..r.cells]
            .iter()
            .map(|c| (c + 1).to_string())
            .collect();
        println!(
            "{:>5} {}   {}",
            r.cells,
            rate(r.accuracy, r.interval, r.paper),
            top.join(" ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_grasp_is_its_seeds_and_the_empty_hand_is_a_class() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let a = collect(&root, ObjectSet::EverydayConstrained, 1, 1000).unwrap();
        // Ten objects once each, then seven empty grasps.
        assert_eq!(a.classes.len(), 11);
        assert_eq!(a.classes[10], "empty");
        assert_eq!(a.data.len(), 17);
        assert_eq!(a.data.features(), 36);
        assert_eq!(a.data.labels()[9..], [9, 10, 10, 10, 10, 10, 10, 10]);
        let b = collect(&root, ObjectSet::EverydayConstrained, 1, 1000).unwrap();
        assert_eq!(a.data, b.data);
        let c = collect(&root, ObjectSet::EverydayConstrained, 1, 2000).unwrap();
        assert_ne!(a.data.row(0), c.data.row(0));
        // An empty grasp never stalls: its two instants are the same, so are its features.
        let empty = a.data.row(12);
        assert_eq!(empty[..18], empty[18..]);
        // The coffee can stalls the actuators before the end of the close.
        let can = a.data.row(0);
        assert!(can[0] < empty[0] - 0.5, "{can:?}");
    }

    #[test]
    fn the_smartcore_baselines_return_our_labels() {
        // Three well separated classes in 4 features, labels 0–2, trained and tested apart.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..90 {
            let c = i % 3;
            rows.push(
                (0..4)
                    .map(|j| if j == c { 5.0 } else { 0.0 } + rng.random_range(-1.0..1.0))
                    .collect(),
            );
            labels.push(c);
        }
        let d = Dataset::new(&rows, &labels, 3).unwrap();
        let folds = stratified_folds(d.labels(), 3, 1);
        let (train, test) = split(&d, &folds, 0);
        for (name, p) in [
            ("naive Bayes", naive_bayes(&train, &test)),
            ("linear SVM", svm(&train, &test, false, 1.0)),
            ("RBF SVM", svm(&train, &test, true, 10.0)),
        ] {
            let correct = p.iter().zip(test.labels()).filter(|(a, b)| a == b).count();
            assert_eq!(correct, test.len(), "{name}: {p:?} vs {:?}", test.labels());
        }
    }
}
