//! Labelled feature rows: what a classifier is trained on and scored against.

use std::fmt;

/// Why a set of rows cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum DatasetError {
    /// A row's length differs from the first row's.
    RowLength {
        row: usize,
        len: usize,
        expected: usize,
    },
    /// A feature is NaN or infinite.
    NotFinite {
        row: usize,
        feature: usize,
        value: f64,
    },
    /// A label names no class.
    Label {
        row: usize,
        label: usize,
        classes: usize,
    },
    /// Rows and labels differ in number.
    LabelCount { rows: usize, labels: usize },
    /// Nothing to train on.
    Empty,
}

impl fmt::Display for DatasetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::RowLength { row, len, expected } => {
                write!(
                    f,
                    "row {row} has {len} features, the first row has {expected}"
                )
            }
            Self::NotFinite {
                row,
                feature,
                value,
            } => {
                write!(
                    f,
                    "row {row}, feature {feature} is {value}, not a finite number"
                )
            }
            Self::Label {
                row,
                label,
                classes,
            } => {
                write!(
                    f,
                    "row {row} has label {label}, but there are only {classes} classes"
                )
            }
            Self::LabelCount { rows, labels } => {
                write!(f, "{rows} rows but {labels} labels")
            }
            Self::Empty => write!(f, "no rows"),
        }
    }
}

impl std::error::Error for DatasetError {}

/// Feature rows (row-major, every row the same length, every value finite) with a class
/// index per row.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    values: Vec<f64>,
    labels: Vec<usize>,
    features: usize,
    classes: usize,
}

impl Dataset {
    /// Checks and packs `rows`; `classes` is the number of classes labels index into (a
    /// class may have no rows, as after [`Dataset::without_classes`]).
    pub fn new(rows: &[Vec<f64>], labels: &[usize], classes: usize) -> Result<Self, DatasetError> {
        if rows.len() != labels.len() {
            return Err(DatasetError::LabelCount {
                rows: rows.len(),
                labels: labels.len(),
            });
        }
        let Some(first) = rows.first() else {
            return Err(DatasetError::Empty);
        };
        let features = first.len();
        let mut values = Vec::with_capacity(rows.len() * features);
        for (row, (r, &label)) in rows.iter().zip(labels).enumerate() {
            if r.len() != features {
                return Err(DatasetError::RowLength {
                    row,
                    len: r.len(),
                    expected: features,
                });
            }
            if let Some((feature, &value)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(DatasetError::NotFinite {
                    row,
                    feature,
                    value,
                });
            }
            if label >= classes {
                return Err(DatasetError::Label {
                    row,
                    label,
                    classes,
                });
            }
            values.extend_from_slice(r);
        }
        Ok(Self {
            values,
            labels: labels.to_vec(),
            features,
            classes,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether there are no rows (never, for a dataset [`Dataset::new`] accepted; a subset
    /// can be empty).
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Features per row.
    pub fn features(&self) -> usize {
        self.features
    }

    /// Number of classes labels index into.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.features..(i + 1) * self.features]
    }

    /// Feature `j` of row `i`.
    pub fn value(&self, i: usize, j: usize) -> f64 {
        self.values[i * self.features + j]
    }

    /// Class of row `i`.
    pub fn label(&self, i: usize) -> usize {
        self.labels[i]
    }

    /// The labels, a class index per row.
    pub fn labels(&self) -> &[usize] {
        &self.labels
    }

    /// The rows at `indices`, in that order (repeats allowed).
    pub fn subset(&self, indices: &[usize]) -> Self {
        let mut values = Vec::with_capacity(indices.len() * self.features);
        for &i in indices {
            values.extend_from_slice(self.row(i));
        }
        Self {
            values,
            labels: indices.iter().map(|&i| self.labels[i]).collect(),
            features: self.features,
            classes: self.classes,
        }
    }

    /// The rows whose class is not in `excluded`; class indices stay as they are, so a
    /// forest trained on the result never predicts an excluded class (002's collaboration
    /// step retrains this way).
    pub fn without_classes(&self, excluded: &[usize]) -> Self {
        let keep: Vec<usize> = (0..self.len())
            .filter(|&i| !excluded.contains(&self.labels[i]))
            .collect();
        self.subset(&keep)
    }

    /// Only the features at `columns`, in that order (a sensor subset, 002 Table 6).
    pub fn select_features(&self, columns: &[usize]) -> Self {
        let mut values = Vec::with_capacity(self.len() * columns.len());
        for i in 0..self.len() {
            values.extend(columns.iter().map(|&j| self.value(i, j)));
        }
        Self {
            values,
            labels: self.labels.clone(),
            features: columns.len(),
            classes: self.classes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_rows_are_named() {
        let rows = vec![vec![1.0, 2.0], vec![3.0]];
        assert_eq!(
            Dataset::new(&rows, &[0, 1], 2).unwrap_err().to_string(),
            "row 1 has 1 features, the first row has 2"
        );
        let rows = vec![vec![1.0, 2.0], vec![3.0, f64::NAN]];
        assert!(matches!(
            Dataset::new(&rows, &[0, 1], 2),
            Err(DatasetError::NotFinite {
                row: 1,
                feature: 1,
                ..
            })
        ));
        let rows = vec![vec![1.0], vec![3.0]];
        assert!(matches!(
            Dataset::new(&rows, &[0, 2], 2),
            Err(DatasetError::Label { row: 1, .. })
        ));
        assert_eq!(Dataset::new(&[], &[], 2), Err(DatasetError::Empty));
    }

    #[test]
    fn subsets_keep_rows_labels_and_columns_together() {
        let rows = vec![
            vec![0.0, 10.0, 20.0],
            vec![1.0, 11.0, 21.0],
            vec![2.0, 12.0, 22.0],
        ];
        let d = Dataset::new(&rows, &[0, 1, 2], 3).unwrap();
        let s = d.subset(&[2, 0, 2]);
        assert_eq!(s.labels(), &[2, 0, 2]);
        assert_eq!(s.row(1), &[0.0, 10.0, 20.0]);
        let w = d.without_classes(&[1]);
        assert_eq!(w.labels(), &[0, 2]);
        assert_eq!(w.row(1), &[2.0, 12.0, 22.0]);
        let c = d.select_features(&[2, 0]);
        assert_eq!(c.row(1), &[21.0, 1.0]);
        assert_eq!(c.features(), 2);
    }
}
