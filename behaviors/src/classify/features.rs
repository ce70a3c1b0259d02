//! The machine-learning features of one grasp (002 §5.2.2): actual actuator positions and
//! raw cell readings at two instants, t1 (the actuators stall on the object) and t2 (the
//! target motion ends). With two actuators and sixteen cells that is 002's 36 features.
//!
//! Raw readings serve: the forest only compares values, so no force calibration is needed.

use super::record::{GraspRecord, RecordLayout};

/// 002's stall threshold: t1 is the first sample at which the summed actuator targets lead
/// the summed actual positions by more than this (rad) (20°).
pub const STALL_THRESHOLD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// The two instants features are taken at, as sample indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Instants {
    /// The actuators stall on the object (002's "Deviation"). A grasp that never stalls
    /// before t2 (nothing in the hand) has t1 = t2.
    pub t1: usize,
    /// The target motion ends: the first sample at which the summed targets reach their
    /// largest value (002's "Target Motion End", 3.25 s into an open-loop grasp).
    pub t2: usize,
    /// Whether the actuators stalled at all.
    pub stalled: bool,
}

/// Finds t1 and t2 in `record` (`None` for an empty record).
pub fn instants(record: &GraspRecord, stall_threshold: f64) -> Option<Instants> {
    if record.is_empty() {
        return None;
    }
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    let mut t2 = 0;
    let mut top = f64::NEG_INFINITY;
    for t in 0..record.len() {
        let s = sum(record.target(t));
        if s > top {
            top = s;
            t2 = t;
        }
    }
    let stall = (0..=t2).find(|&t| sum(record.target(t)) - sum(record.actual(t)) > stall_threshold);
    Some(Instants {
        t1: stall.unwrap_or(t2),
        t2,
        stalled: stall.is_some(),
    })
}

/// Which feature is which: for each instant, the actual actuator positions, then the cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FeatureLayout {
    pub record: RecordLayout,
}

impl FeatureLayout {
    /// The layout of features taken from records of `record`'s shape.
    pub fn new(record: RecordLayout) -> Self {
        Self { record }
    }

    /// Features per grasp: 2 × (actuators + cells).
    pub fn len(&self) -> usize {
        2 * self.per_instant()
    }

    /// Never: a grasp always has its two instants.
    pub fn is_empty(&self) -> bool {
        false
    }

    fn per_instant(&self) -> usize {
        self.record.actuators + self.record.cells
    }

    /// The name of feature `j`, as 002's Fig. 16 labels them ("t1 actuator 1", "t2 cell 16";
    /// numbered from 1).
    pub fn name(&self, j: usize) -> String {
        let instant = 1 + j / self.per_instant();
        let k = j % self.per_instant();
        if k < self.record.actuators {
            format!("t{instant} actuator {}", k + 1)
        } else {
            format!("t{instant} cell {}", k - self.record.actuators + 1)
        }
    }

    /// The columns that remain when only `cells` (0-based) are kept: every actuator
    /// position and the kept cells, at both instants (002 Table 6's sensor reductions).
    pub fn columns_with_cells(&self, cells: &[usize]) -> Vec<usize> {
        let a = self.record.actuators;
        let mut columns = Vec::new();
        for instant in 0..2 {
            let base = instant * self.per_instant();
            columns.extend(base..base + a);
            columns.extend(cells.iter().map(|&c| base + a + c));
        }
        columns
    }

    /// The cells ranked by importance, most important first: a cell scores the sum of its
    /// two features' importances (002 §6.1.2 picks its 4-, 6- and 8-sensor layouts so).
    pub fn rank_cells(&self, importance: &[f64]) -> Vec<usize> {
        assert_eq!(importance.len(), self.len(), "one importance per feature");
        let a = self.record.actuators;
        let score = |c: usize| importance[a + c] + importance[self.per_instant() + a + c];
        let mut cells: Vec<usize> = (0..self.record.cells).collect();
        cells.sort_by(|&x, &y| score(y).total_cmp(&score(x)).then(x.cmp(&y)));
        cells
    }
}

/// The features of `record` at `at`: the actual actuator positions and the cell readings at
/// t1, then at t2.
pub fn features(record: &GraspRecord, at: Instants) -> Vec<f64> {
    let mut f = Vec::with_capacity(FeatureLayout::new(record.layout).len());
    for t in [at.t1, at.t2] {
        f.extend_from_slice(record.actual(t));
        f.extend_from_slice(record.cells(t));
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAYOUT: RecordLayout = RecordLayout {
        actuators: 2,
        cells: 3,
    };

    /// Targets ramp 0.1 rad per sample to 1.0 and hold; actual positions follow until
    /// `stall_at`, then stop. Cell k reads k + t.
    fn ramp(stall_at: usize) -> GraspRecord {
        let mut r = GraspRecord::new(0.01, LAYOUT);
        for t in 0..15 {
            let target = (0.1 * t as f64).min(1.0);
            let actual = if t < stall_at {
                target
            } else {
                0.1 * stall_at as f64
            };
            let cells: Vec<f64> = (0..3).map(|k| (k + t) as f64).collect();
            r.push(
                &[target, target],
                &[actual.min(target), actual.min(target)],
                &cells,
            )
            .unwrap();
        }
        r
    }

    #[test]
    fn t1_is_the_stall_and_t2_the_end_of_the_target_motion() {
        let r = ramp(4);
        // At sample t ≥ 4 the two actuators lag by 2 · 0.1 · (t − 4) rad; more than 20°
        // (0.349 rad) first at t = 6.
        let at = instants(&r, STALL_THRESHOLD).unwrap();
        assert_eq!(
            at,
            Instants {
                t1: 6,
                t2: 10,
                stalled: true
            }
        );
        let f = features(&r, at);
        assert_eq!(f.len(), 10);
        assert_eq!(&f[..5], &[0.4, 0.4, 6.0, 7.0, 8.0]);
        assert_eq!(&f[5..], &[0.4, 0.4, 10.0, 11.0, 12.0]);
    }

    #[test]
    fn a_grasp_that_never_stalls_takes_both_instants_at_the_end_of_the_motion() {
        let at = instants(&ramp(100), STALL_THRESHOLD).unwrap();
        assert_eq!(
            at,
            Instants {
                t1: 10,
                t2: 10,
                stalled: false
            }
        );
        assert_eq!(
            instants(&GraspRecord::new(0.01, LAYOUT), STALL_THRESHOLD),
            None
        );
    }

    #[test]
    fn features_are_named_and_cell_subsets_keep_the_actuators() {
        let l = FeatureLayout::new(RecordLayout {
            actuators: 2,
            cells: 16,
        });
        assert_eq!(l.len(), 36);
        assert_eq!(l.name(0), "t1 actuator 1");
        assert_eq!(l.name(17), "t1 cell 16");
        assert_eq!(l.name(20), "t2 cell 1");
        let l = FeatureLayout::new(LAYOUT);
        assert_eq!(l.columns_with_cells(&[2]), vec![0, 1, 4, 5, 6, 9]);
        // Cell 1 matters at t1, cell 2 at t2 a little more: 2 first, then 1, then 0.
        let imp = [0.9, 0.9, 0.0, 0.5, 0.0, 0.9, 0.9, 0.0, 0.0, 0.6];
        assert_eq!(l.rank_cells(&imp), vec![2, 1, 0]);
    }
}
