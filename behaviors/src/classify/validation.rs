//! Scoring a classifier on rows it was not trained on: stratified k-fold cross-validation
//! (002 §6: 10-fold).

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::dataset::Dataset;

/// Splits the rows of `labels` into `k` folds, each holding about 1/k of every class's rows
/// (drawn at random by `seed`). Returns each fold's row indices.
pub fn stratified_folds(labels: &[usize], k: usize, seed: u64) -> Vec<Vec<usize>> {
    assert!(k >= 2, "cross-validation needs at least two folds");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let classes = labels.iter().max().map_or(0, |&c| c + 1);
    let mut folds = vec![Vec::new(); k];
    // Dealing each class's shuffled rows round the folds, starting where the last class
    // stopped, keeps fold sizes within one of each other.
    let mut next = 0;
    for class in 0..classes {
        let mut rows: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == class).collect();
        rows.shuffle(&mut rng);
        for i in rows {
            folds[next].push(i);
            next = (next + 1) % k;
        }
    }
    folds
}

/// The training rows and test rows of fold `fold`.
pub fn split(data: &Dataset, folds: &[Vec<usize>], fold: usize) -> (Dataset, Dataset) {
    let train: Vec<usize> = folds
        .iter()
        .enumerate()
        .filter(|&(f, _)| f != fold)
        .flat_map(|(_, rows)| rows.iter().copied())
        .collect();
    (data.subset(&train), data.subset(&folds[fold]))
}

/// Cross-validated counts: how many of all rows were classified correctly when each fold
/// was predicted by a model trained on the other folds. `fit_predict` trains on its first
/// argument and returns its predictions for the second's rows.
pub fn cross_validate(
    data: &Dataset,
    folds: &[Vec<usize>],
    mut fit_predict: impl FnMut(&Dataset, &Dataset) -> Vec<usize>,
) -> (usize, usize) {
    let mut correct = 0;
    let mut total = 0;
    for fold in 0..folds.len() {
        let (train, test) = split(data, folds, fold);
        let predicted = fit_predict(&train, &test);
        correct += predicted
            .iter()
            .zip(test.labels())
            .filter(|(p, l)| p == l)
            .count();
        total += test.len();
    }
    (correct, total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_partition_the_rows_and_balance_the_classes() {
        let labels: Vec<usize> = (0..103).map(|i| if i < 70 { 0 } else { 1 }).collect();
        let folds = stratified_folds(&labels, 10, 1);
        let mut all: Vec<usize> = folds.concat();
        all.sort_unstable();
        assert_eq!(all, (0..103).collect::<Vec<_>>());
        for f in &folds {
            let ones = f.iter().filter(|&&i| labels[i] == 1).count();
            assert!((10..=11).contains(&f.len()), "{}", f.len());
            assert!((3..=4).contains(&ones), "{ones}");
        }
    }
}
