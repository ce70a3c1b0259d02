//! Our random forest against an independent implementation (smartcore's
//! `RandomForestClassifier`): on the same public datasets and the same cross-validation
//! folds, the two must reach accuracies within [`TOLERANCE`] of each other.

use smartcore::dataset::{breast_cancer, iris};
use smartcore::ensemble::random_forest_classifier::{
    RandomForestClassifier, RandomForestClassifierParameters,
};
use smartcore::linalg::basic::matrix::DenseMatrix;
use tendon_behaviors::classify::dataset::Dataset;
use tendon_behaviors::classify::forest::{Forest, ForestConfig};
use tendon_behaviors::classify::validation::{cross_validate, stratified_folds};

/// Largest difference in cross-validated accuracy allowed between the two forests: both
/// grow Gini trees to purity with ⌊√features⌋ features per split and 100 trees, so they
/// differ only in their random draws and tie rules.
const TOLERANCE: f64 = 0.03;

fn ours(train: &Dataset, test: &Dataset) -> Vec<usize> {
    let forest = Forest::train(train, &ForestConfig::new(100, 11)).forest;
    (0..test.len())
        .map(|i| forest.predict(test.row(i)).0)
        .collect()
}

fn smartcore(train: &Dataset, test: &Dataset) -> Vec<usize> {
    let rows = |d: &Dataset| (0..d.len()).map(|i| d.row(i).to_vec()).collect::<Vec<_>>();
    let x = DenseMatrix::from_2d_vec(&rows(train)).unwrap();
    let y: Vec<u32> = train.labels().iter().map(|&l| l as u32).collect();
    let params = RandomForestClassifierParameters::default()
        .with_n_trees(100)
        .with_seed(11);
    let model = RandomForestClassifier::fit(&x, &y, params).unwrap();
    let predicted: Vec<u32> = model
        .predict(&DenseMatrix::from_2d_vec(&rows(test)).unwrap())
        .unwrap();
    predicted.into_iter().map(|c| c as usize).collect()
}

fn check(name: &str, data: smartcore::dataset::Dataset<f32, u32>, floor: f64) {
    let rows: Vec<Vec<f64>> = data
        .data
        .chunks(data.num_features)
        .map(|r| r.iter().map(|&v| v as f64).collect())
        .collect();
    let labels: Vec<usize> = data.target.iter().map(|&c| c as usize).collect();
    let classes = labels.iter().max().unwrap() + 1;
    let d = Dataset::new(&rows, &labels, classes).unwrap();
    let folds = stratified_folds(d.labels(), 10, 5);
    let (a, n) = cross_validate(&d, &folds, ours);
    let (b, _) = cross_validate(&d, &folds, smartcore);
    let (a, b) = (a as f64 / n as f64, b as f64 / n as f64);
    println!("{name}: ours {a:.4}, smartcore {b:.4} (10-fold, {n} rows)");
    assert!(a >= floor, "{name}: ours {a}");
    assert!(
        (a - b).abs() <= TOLERANCE,
        "{name}: ours {a}, smartcore {b}"
    );
}

#[test]
fn iris_accuracy_matches_smartcore() {
    check("iris", iris::load_dataset(), 0.9);
}

#[test]
fn breast_cancer_accuracy_matches_smartcore() {
    check("breast cancer", breast_cancer::load_dataset(), 0.9);
}
