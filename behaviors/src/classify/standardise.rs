//! Feature scaling for the baselines that need it (LDA's regularised covariance, the
//! network's gradient steps): each feature centred on its training mean and divided by its
//! training standard deviation (a constant feature by 1).

use nalgebra::{DMatrix, DVector};

use super::dataset::Dataset;

/// Per-feature mean and standard deviation of a training set.
#[derive(Debug, Clone, PartialEq)]
pub struct Standardiser {
    mean: DVector<f64>,
    scale: DVector<f64>,
}

impl Standardiser {
    /// The scaling of `data`'s features.
    pub fn fit(data: &Dataset) -> Self {
        let (n, p) = (data.len() as f64, data.features());
        let mean = DVector::from_fn(p, |j, _| {
            (0..data.len()).map(|i| data.value(i, j)).sum::<f64>() / n
        });
        let scale = DVector::from_fn(p, |j, _| {
            let var = (0..data.len())
                .map(|i| (data.value(i, j) - mean[j]).powi(2))
                .sum::<f64>()
                / n;
            if var > 1e-24 { var.sqrt() } else { 1.0 }
        });
        Self { mean, scale }
    }

    /// One row, scaled.
    pub fn row(&self, row: &[f64]) -> DVector<f64> {
        DVector::from_fn(row.len(), |j, _| (row[j] - self.mean[j]) / self.scale[j])
    }

    /// Every row of `data`, scaled, as the rows of a matrix.
    pub fn matrix(&self, data: &Dataset) -> DMatrix<f64> {
        DMatrix::from_fn(data.len(), data.features(), |i, j| {
            (data.value(i, j) - self.mean[j]) / self.scale[j]
        })
    }
}
