//! One classification tree of a random forest: CART on the Gini index, grown until its
//! leaves are pure, with a fresh random subset of the features tried at every split
//! (Breiman 2001, as 002 §5.2.1 uses it).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::argmax;
use super::dataset::Dataset;

/// A node of a grown tree. Children always come after their parent in [`Tree::nodes`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// Rows with `row[feature] <= threshold` go to `left`, the others to `right`.
    Split {
        feature: u32,
        threshold: f64,
        left: u32,
        right: u32,
    },
    /// Every training row that reached here is of `class` (or, where no feature separates
    /// them, `class` is the most frequent; ties go to the lowest index).
    Leaf { class: u32 },
}

/// A grown tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    nodes: Vec<Node>,
}

/// A node still to be grown: its index in the tree and its rows' range in the work list.
struct Pending {
    node: usize,
    lo: usize,
    hi: usize,
}

/// The best split found at a node.
struct Cut {
    feature: usize,
    threshold: f64,
    /// Σ over both sides of Σ_c n_c² / n_side: the larger, the lower the weighted Gini index.
    purity: f64,
}

impl Tree {
    /// Grows a tree on the rows `rows` of `data` (a bootstrap sample: repeats allowed),
    /// trying `features_per_split` features at each split (more only while none of those
    /// tried separates the node's rows).
    pub fn grow(
        data: &Dataset,
        rows: &[usize],
        features_per_split: usize,
        rng: &mut impl Rng,
    ) -> Self {
        let classes = data.classes();
        let mut work = rows.to_vec();
        let mut order: Vec<usize> = (0..data.features()).collect();
        let mut scratch: Vec<(f64, usize)> = Vec::with_capacity(rows.len());
        let mut counts = vec![0usize; classes];
        let mut left = vec![0usize; classes];
        let mut nodes = vec![Node::Leaf { class: 0 }];
        let mut pending = vec![Pending {
            node: 0,
            lo: 0,
            hi: work.len(),
        }];
        while let Some(Pending { node, lo, hi }) = pending.pop() {
            counts.iter_mut().for_each(|c| *c = 0);
            for &i in &work[lo..hi] {
                counts[data.label(i)] += 1;
            }
            let majority = argmax(&counts);
            let cut = if counts[majority] == hi - lo {
                None
            } else {
                best_cut(
                    data,
                    &work[lo..hi],
                    &counts,
                    &mut left,
                    &mut order,
                    features_per_split,
                    &mut scratch,
                    rng,
                )
            };
            let Some(cut) = cut else {
                nodes[node] = Node::Leaf {
                    class: majority as u32,
                };
                continue;
            };
            let mid = partition(&mut work[lo..hi], |i| {
                data.value(i, cut.feature) <= cut.threshold
            }) + lo;
            let (l, r) = (nodes.len(), nodes.len() + 1);
            nodes.push(Node::Leaf { class: 0 });
            nodes.push(Node::Leaf { class: 0 });
            nodes[node] = Node::Split {
                feature: cut.feature as u32,
                threshold: cut.threshold,
                left: l as u32,
                right: r as u32,
            };
            pending.push(Pending {
                node: r,
                lo: mid,
                hi,
            });
            pending.push(Pending {
                node: l,
                lo,
                hi: mid,
            });
        }
        Self { nodes }
    }

    /// The class this tree votes for `row` (a row of the features it was grown on).
    #[inline]
    pub fn predict(&self, row: &[f64]) -> usize {
        let mut n = 0usize;
        loop {
            match self.nodes[n] {
                Node::Split {
                    feature,
                    threshold,
                    left,
                    right,
                } => {
                    n = if row[feature as usize] <= threshold {
                        left
                    } else {
                        right
                    } as usize;
                }
                Node::Leaf { class } => return class as usize,
            }
        }
    }

    /// The nodes, root first.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Checks that every split names a feature below `features`, every leaf a class below
    /// `classes`, and every child comes after its parent (so prediction terminates): what
    /// a tree read from a file must satisfy before it is used.
    pub fn check(&self, features: usize, classes: usize) -> Result<(), String> {
        if self.nodes.is_empty() {
            return Err("a tree has no nodes".into());
        }
        for (i, node) in self.nodes.iter().enumerate() {
            match *node {
                Node::Split {
                    feature,
                    threshold,
                    left,
                    right,
                } => {
                    if feature as usize >= features {
                        return Err(format!(
                            "node {i} splits on feature {feature} of {features}"
                        ));
                    }
                    if !threshold.is_finite() {
                        return Err(format!("node {i} has threshold {threshold}"));
                    }
                    for child in [left, right] {
                        if child as usize <= i || child as usize >= self.nodes.len() {
                            return Err(format!("node {i} has child {child} out of order"));
                        }
                    }
                }
                Node::Leaf { class } => {
                    if class as usize >= classes {
                        return Err(format!("node {i} votes class {class} of {classes}"));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The split of `rows` of lowest weighted Gini index over a random subset of the features,
/// or `None` when no feature tried takes two values among them.
#[allow(clippy::too_many_arguments)]
fn best_cut(
    data: &Dataset,
    rows: &[usize],
    counts: &[usize],
    left: &mut [usize],
    order: &mut [usize],
    features_per_split: usize,
    scratch: &mut Vec<(f64, usize)>,
    rng: &mut impl Rng,
) -> Option<Cut> {
    let n = rows.len();
    let mut best: Option<Cut> = None;
    // A partial Fisher–Yates shuffle draws the features one at a time, without repeats.
    for k in 0..order.len() {
        if k >= features_per_split && best.is_some() {
            break;
        }
        let pick = rng.random_range(k..order.len());
        order.swap(k, pick);
        let feature = order[k];
        scratch.clear();
        scratch.extend(
            rows.iter()
                .map(|&i| (data.value(i, feature), data.label(i))),
        );
        scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        left.iter_mut().for_each(|c| *c = 0);
        // Σ_c n_c² on each side, updated as rows cross from right to left.
        let mut left_sq = 0.0f64;
        let mut right_sq: f64 = counts.iter().map(|&c| (c * c) as f64).sum();
        for s in 0..n - 1 {
            let (value, class) = scratch[s];
            let (l, r) = (left[class] as f64, (counts[class] - left[class]) as f64);
            left_sq += 2.0 * l + 1.0;
            right_sq -= 2.0 * r - 1.0;
            left[class] += 1;
            let next = scratch[s + 1].0;
            if next <= value {
                continue;
            }
            let nl = (s + 1) as f64;
            let purity = left_sq / nl + right_sq / (n as f64 - nl);
            if best.as_ref().is_none_or(|b| purity > b.purity) {
                let mut threshold = value + (next - value) / 2.0;
                if threshold >= next {
                    threshold = value;
                }
                best = Some(Cut {
                    feature,
                    threshold,
                    purity,
                });
            }
        }
    }
    // The shuffled order stays as it is: the next node draws afresh from it.
    best
}

/// Moves the items satisfying `goes_left` to the front; returns how many there are.
fn partition(items: &mut [usize], goes_left: impl Fn(usize) -> bool) -> usize {
    let mut mid = 0;
    for k in 0..items.len() {
        if goes_left(items[k]) {
            items.swap(mid, k);
            mid += 1;
        }
    }
    mid
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn data(rows: &[(f64, f64, usize)]) -> Dataset {
        let r: Vec<Vec<f64>> = rows.iter().map(|&(a, b, _)| vec![a, b]).collect();
        let l: Vec<usize> = rows.iter().map(|&(_, _, c)| c).collect();
        Dataset::new(&r, &l, 3).unwrap()
    }

    #[test]
    fn a_fully_grown_tree_fits_its_training_rows() {
        // An XOR of the two features plus a third class far out: no single cut is pure.
        let d = data(&[
            (0.0, 0.0, 0),
            (1.0, 1.0, 0),
            (0.0, 1.0, 1),
            (1.0, 0.0, 1),
            (5.0, 5.0, 2),
            (5.0, 6.0, 2),
        ]);
        let rows: Vec<usize> = (0..d.len()).collect();
        let tree = Tree::grow(&d, &rows, 1, &mut ChaCha8Rng::seed_from_u64(1));
        for i in 0..d.len() {
            assert_eq!(tree.predict(d.row(i)), d.label(i), "row {i}");
        }
        tree.check(2, 3).unwrap();
    }

    #[test]
    fn rows_no_feature_separates_make_a_majority_leaf() {
        let d = data(&[(1.0, 2.0, 1), (1.0, 2.0, 1), (1.0, 2.0, 0)]);
        let tree = Tree::grow(&d, &[0, 1, 2], 2, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(tree.nodes(), &[Node::Leaf { class: 1 }]);
    }

    #[test]
    fn thresholds_fall_between_the_values_they_separate() {
        let d = data(&[(1.0, 0.0, 0), (1.0, 0.0, 0), (3.0, 0.0, 1)]);
        let tree = Tree::grow(&d, &[0, 1, 2], 2, &mut ChaCha8Rng::seed_from_u64(3));
        let Node::Split {
            feature, threshold, ..
        } = tree.nodes()[0]
        else {
            panic!("{tree:?}")
        };
        assert_eq!((feature, threshold), (0, 2.0));
        assert_eq!(tree.predict(&[1.9, 0.0]), 0);
        assert_eq!(tree.predict(&[2.1, 0.0]), 1);
    }

    #[test]
    fn a_corrupt_tree_is_refused() {
        let t = Tree {
            nodes: vec![Node::Split {
                feature: 0,
                threshold: 1.0,
                left: 0,
                right: 1,
            }],
        };
        assert!(t.check(1, 1).unwrap_err().contains("out of order"));
        let t = Tree {
            nodes: vec![Node::Leaf { class: 4 }],
        };
        assert!(t.check(1, 2).unwrap_err().contains("class 4"));
    }
}
