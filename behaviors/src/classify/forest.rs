//! Breiman's random forest (002 §5.2.1): trees grown on bootstrap samples with a random
//! feature subset per split, voting; out-of-bag error and out-of-bag permutation importance
//! (002 §5.2.3).
//!
//! Written here rather than taken from a crate (see `shared/reference/crates.md` §1):
//! smartcore's forest has neither class probabilities nor importances and keeps its
//! bootstrap masks private, linfa's "random forest" is bagging with one feature subset per
//! tree, and `randomforest` has no out-of-bag data. Importance needs each tree's
//! out-of-bag rows, and a seeded `ChaCha8` stream makes a forest bit-exact across runs and
//! machines. `tests/forest_reference.rs` checks its accuracy against smartcore's forest.
//!
//! Probabilities are vote fractions: with fully grown trees every leaf is pure, so that is
//! also the mean of the leaves' class distributions.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::argmax;
use super::dataset::Dataset;
use super::tree::Tree;

/// How a forest is grown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ForestConfig {
    /// Number of trees (002: 10 for speed, 100 for accuracy).
    pub trees: usize,
    /// Features tried at each split; `None` is Breiman's ⌊√features⌋.
    pub features_per_split: Option<usize>,
    /// Seed of the bootstrap samples and feature draws.
    pub seed: u64,
}

impl ForestConfig {
    /// `trees` trees, Breiman's features per split, seed `seed`.
    pub fn new(trees: usize, seed: u64) -> Self {
        Self {
            trees,
            features_per_split: None,
            seed,
        }
    }
}

/// A grown forest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Forest {
    trees: Vec<Tree>,
    features: usize,
    classes: usize,
}

/// A forest with what it was grown from: each tree's out-of-bag rows, which the
/// out-of-bag error and the permutation importance need.
#[derive(Debug, Clone)]
pub struct Trained {
    pub forest: Forest,
    /// For each tree, the training rows its bootstrap sample left out.
    pub out_of_bag: Vec<Vec<usize>>,
}

/// Out-of-bag permutation importance of every feature.
#[derive(Debug, Clone, PartialEq)]
pub struct Importance {
    /// Per feature, the drop in a tree's out-of-bag accuracy when the feature's values are
    /// permuted among its out-of-bag rows, averaged over the trees (002's I_m, with the
    /// sign that makes a useful feature positive, and as a fraction of the rows).
    pub raw: Vec<f64>,
    /// `raw` divided by its largest value, so the most important feature scores 1 whatever
    /// the problem (002 normalises "to facilitate comparisons"); all zeros when no feature
    /// matters.
    pub normalised: Vec<f64>,
}

impl Forest {
    /// Grows `config.trees` trees on `data`.
    ///
    /// # Panics
    /// If `config.trees` is 0 (a forest must vote).
    pub fn train(data: &Dataset, config: &ForestConfig) -> Trained {
        assert!(config.trees > 0, "a forest needs at least one tree");
        let n = data.len();
        let mtry = config
            .features_per_split
            .unwrap_or_else(|| (data.features() as f64).sqrt().floor() as usize)
            .clamp(1, data.features().max(1));
        let mut seeds = ChaCha8Rng::seed_from_u64(config.seed);
        let mut trees = Vec::with_capacity(config.trees);
        let mut out_of_bag = Vec::with_capacity(config.trees);
        let mut in_bag = vec![false; n];
        for _ in 0..config.trees {
            // Each tree its own stream, so that tree k does not depend on how tree k−1 grew.
            let mut rng = ChaCha8Rng::seed_from_u64(seeds.random());
            in_bag.iter_mut().for_each(|b| *b = false);
            let sample: Vec<usize> = (0..n)
                .map(|_| {
                    let i = rng.random_range(0..n);
                    in_bag[i] = true;
                    i
                })
                .collect();
            trees.push(Tree::grow(data, &sample, mtry, &mut rng));
            out_of_bag.push((0..n).filter(|&i| !in_bag[i]).collect());
        }
        Trained {
            forest: Forest {
                trees,
                features: data.features(),
                classes: data.classes(),
            },
            out_of_bag,
        }
    }

    /// Features a row must have.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Classes the forest votes among.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// The trees.
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// Checks a forest read from a file: it has trees, and every tree fits its features and
    /// classes ([`Tree::check`]).
    pub fn check(&self) -> Result<(), String> {
        if self.trees.is_empty() {
            return Err("a forest needs at least one tree".into());
        }
        for (k, t) in self.trees.iter().enumerate() {
            t.check(self.features, self.classes)
                .map_err(|e| format!("tree {k}: {e}"))?;
        }
        Ok(())
    }

    /// Counts each class's votes for `row` into `votes` (length [`Forest::classes`]),
    /// allocating nothing.
    pub fn votes_into(&self, row: &[f64], votes: &mut [u32]) {
        debug_assert_eq!(row.len(), self.features);
        votes.iter_mut().for_each(|v| *v = 0);
        for t in &self.trees {
            votes[t.predict(row)] += 1;
        }
    }

    /// Each class's share of the votes for `row`.
    pub fn probabilities(&self, row: &[f64]) -> Vec<f64> {
        let mut votes = vec![0; self.classes];
        self.votes_into(row, &mut votes);
        votes
            .iter()
            .map(|&v| v as f64 / self.trees.len() as f64)
            .collect()
    }

    /// The class with most votes for `row` (the lowest index on a tie), and its share.
    pub fn predict(&self, row: &[f64]) -> (usize, f64) {
        let p = self.probabilities(row);
        let best = argmax(&p);
        (best, p[best])
    }

    /// Fraction of `data`'s rows the forest classifies correctly.
    pub fn accuracy(&self, data: &Dataset) -> f64 {
        let correct = (0..data.len())
            .filter(|&i| self.predict(data.row(i)).0 == data.label(i))
            .count();
        correct as f64 / data.len() as f64
    }
}

impl Trained {
    /// The out-of-bag error: each training row classified by the trees that did not see it,
    /// over the rows at least one tree left out (`None` if every tree saw every row).
    pub fn out_of_bag_error(&self, data: &Dataset) -> Option<f64> {
        let mut votes = vec![vec![0u32; data.classes()]; data.len()];
        for (tree, oob) in self.forest.trees.iter().zip(&self.out_of_bag) {
            for &i in oob {
                votes[i][tree.predict(data.row(i))] += 1;
            }
        }
        let voted: Vec<usize> = (0..data.len())
            .filter(|&i| votes[i].iter().any(|&v| v > 0))
            .collect();
        if voted.is_empty() {
            return None;
        }
        let wrong = voted
            .iter()
            .filter(|&&i| argmax(&votes[i]) != data.label(i))
            .count();
        Some(wrong as f64 / voted.len() as f64)
    }

    /// Breiman's out-of-bag permutation importance on the training `data`: for each tree and
    /// feature m, correct votes on its untouched out-of-bag rows minus correct votes with
    /// feature m permuted among those rows (002 §5.2.3), as a fraction of the rows and
    /// averaged over the trees. `seed` draws the permutations.
    pub fn permutation_importance(&self, data: &Dataset, seed: u64) -> Importance {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut raw = vec![0.0; data.features()];
        let mut row = vec![0.0; data.features()];
        let mut permuted: Vec<usize> = Vec::new();
        let mut trees = 0usize;
        for (tree, oob) in self.forest.trees.iter().zip(&self.out_of_bag) {
            if oob.is_empty() {
                continue;
            }
            trees += 1;
            let untouched = oob
                .iter()
                .filter(|&&i| tree.predict(data.row(i)) == data.label(i))
                .count();
            for (m, score) in raw.iter_mut().enumerate() {
                permuted.clear();
                permuted.extend_from_slice(oob);
                permuted.shuffle(&mut rng);
                let mut correct = 0usize;
                for (&i, &donor) in oob.iter().zip(&permuted) {
                    row.copy_from_slice(data.row(i));
                    row[m] = data.value(donor, m);
                    correct += usize::from(tree.predict(&row) == data.label(i));
                }
                *score += (untouched as f64 - correct as f64) / oob.len() as f64;
            }
        }
        if trees > 0 {
            raw.iter_mut().for_each(|s| *s /= trees as f64);
        }
        let top = raw.iter().copied().fold(0.0f64, f64::max);
        let normalised = raw
            .iter()
            .map(|&s| if top > 0.0 { s / top } else { 0.0 })
            .collect();
        Importance { raw, normalised }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two classes that differ in feature 0 only (uniform on [−1, 1] and on [−1, 1] + 2);
    /// features 1–5 are noise.
    fn informative_first_feature(n: usize, seed: u64) -> Dataset {
        two_classes(n, 2.0, seed)
    }

    /// As [`informative_first_feature`] with the second class shifted by `shift`.
    fn two_classes(n: usize, shift: f64, seed: u64) -> Dataset {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..n {
            let class = i % 2;
            let mut r: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            r[0] += shift * class as f64;
            rows.push(r);
            labels.push(class);
        }
        Dataset::new(&rows, &labels, 2).unwrap()
    }

    #[test]
    fn the_same_seed_grows_the_same_forest_and_another_seed_another() {
        let d = informative_first_feature(80, 1);
        let a = Forest::train(&d, &ForestConfig::new(10, 7)).forest;
        let b = Forest::train(&d, &ForestConfig::new(10, 7)).forest;
        let c = Forest::train(&d, &ForestConfig::new(10, 8)).forest;
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn out_of_bag_rows_are_the_rows_each_bootstrap_missed() {
        let d = informative_first_feature(200, 2);
        let t = Forest::train(&d, &ForestConfig::new(50, 1));
        // A bootstrap of n leaves out about (1 − 1/n)ⁿ ≈ e⁻¹ of the rows.
        let mean = t.out_of_bag.iter().map(Vec::len).sum::<usize>() as f64 / 50.0 / 200.0;
        assert!((mean - (-1.0f64).exp()).abs() < 0.03, "{mean}");
    }

    #[test]
    fn out_of_bag_error_estimates_the_error_on_new_rows() {
        let train = two_classes(300, 1.0, 3);
        let test = two_classes(2000, 1.0, 4);
        let t = Forest::train(&train, &ForestConfig::new(100, 1));
        let oob = t.out_of_bag_error(&train).unwrap();
        let held_out = 1.0 - t.forest.accuracy(&test);
        // The classes overlap on [0, 1] (Bayes error 25 %), so neither is near zero; they agree.
        assert!(
            held_out > 0.1 && (oob - held_out).abs() < 0.05,
            "oob {oob}, held out {held_out}"
        );
        // The training rows themselves are fitted almost perfectly: the oob error is not
        // the resubstitution error.
        assert!(1.0 - t.forest.accuracy(&train) < oob / 2.0);
    }

    #[test]
    fn permutation_importance_finds_the_one_feature_that_carries_the_class() {
        let d = informative_first_feature(300, 5);
        let t = Forest::train(&d, &ForestConfig::new(100, 2));
        let imp = t.permutation_importance(&d, 9);
        assert_eq!(imp.normalised[0], 1.0);
        assert!(imp.raw[0] > 0.2, "{:?}", imp.raw);
        for m in 1..6 {
            assert!(imp.normalised[m] < 0.1, "feature {m}: {:?}", imp.normalised);
        }
    }

    #[test]
    fn probabilities_are_vote_shares() {
        let d = informative_first_feature(100, 6);
        let f = Forest::train(&d, &ForestConfig::new(10, 3)).forest;
        let p = f.probabilities(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            p.iter()
                .all(|&x| (x * 10.0 - (x * 10.0).round()).abs() < 1e-9)
        );
        assert_eq!(f.predict(&[-3.0, 0.0, 0.0, 0.0, 0.0, 0.0]).0, 0);
        assert_eq!(f.predict(&[5.0, 0.0, 0.0, 0.0, 0.0, 0.0]).0, 1);
    }

    #[test]
    fn trees_that_do_not_fit_the_layout_are_refused() {
        let d = informative_first_feature(40, 7);
        let f = Forest::train(&d, &ForestConfig::new(3, 3)).forest;
        let with = |trees: Vec<Tree>, features: usize| Forest {
            trees,
            features,
            classes: 2,
        };
        assert!(with(f.trees().to_vec(), 6).check().is_ok());
        let e = with(f.trees().to_vec(), 0).check().unwrap_err();
        assert!(e.starts_with("tree 0: node 0 splits on feature"), "{e}");
        assert!(with(Vec::new(), 6).check().is_err());
    }
}
