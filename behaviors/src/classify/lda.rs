//! Linear discriminant analysis, one of 002's baselines (Table 5): Gaussian classes sharing
//! one covariance; a row goes to the class of largest δ_k(x) = μ_kᵀ Σ⁻¹ x − ½ μ_kᵀ Σ⁻¹ μ_k
//! + ln π_k. Written here: smartcore's LDA only projects, it does not classify.
//!
//! On standardised features, with a ridge of [`RIDGE`] on the pooled covariance: grasp
//! features are collinear (both actuators move together; an empty grasp's t1 and t2
//! coincide), which leaves the plain covariance singular.

use nalgebra::{DMatrix, DVector};

use super::dataset::Dataset;
use super::standardise::Standardiser;

/// Added to the pooled covariance's diagonal (standardised units).
pub const RIDGE: f64 = 1e-3;

/// A fitted LDA.
#[derive(Debug, Clone)]
pub struct Lda {
    scaling: Standardiser,
    /// Σ⁻¹ μ_k, one column per class.
    weights: DMatrix<f64>,
    /// −½ μ_kᵀ Σ⁻¹ μ_k + ln π_k; −∞ for a class with no rows.
    offsets: DVector<f64>,
}

impl Lda {
    /// Fits the class means and pooled covariance of `data`.
    pub fn fit(data: &Dataset) -> Self {
        let scaling = Standardiser::fit(data);
        let x = scaling.matrix(data);
        let (n, p, k) = (data.len(), data.features(), data.classes());
        let mut means = DMatrix::zeros(p, k);
        let mut counts = vec![0usize; k];
        for i in 0..n {
            let c = data.label(i);
            counts[c] += 1;
            for j in 0..p {
                means[(j, c)] += x[(i, j)];
            }
        }
        for (c, &m) in counts.iter().enumerate().filter(|(_, m)| **m > 0) {
            means.column_mut(c).iter_mut().for_each(|v| *v /= m as f64);
        }
        let mut cov = DMatrix::<f64>::zeros(p, p);
        for i in 0..n {
            let d = x.row(i).transpose() - means.column(data.label(i));
            cov += &d * d.transpose();
        }
        let dof = (n.saturating_sub(counts.iter().filter(|&&c| c > 0).count())).max(1) as f64;
        cov /= dof;
        for j in 0..p {
            cov[(j, j)] += RIDGE;
        }
        let chol = cov
            .cholesky()
            .expect("a ridged covariance is positive definite");
        let weights = chol.solve(&means);
        let offsets = DVector::from_fn(k, |c, _| {
            if counts[c] == 0 {
                return f64::NEG_INFINITY;
            }
            -0.5 * means.column(c).dot(&weights.column(c)) + (counts[c] as f64 / n as f64).ln()
        });
        Self {
            scaling,
            weights,
            offsets,
        }
    }

    /// The class of largest discriminant for `row`.
    pub fn predict(&self, row: &[f64]) -> usize {
        let x = self.scaling.row(row);
        let scores = self.weights.transpose() * x + &self.offsets;
        scores.argmax().0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn lda_separates_gaussian_classes_with_a_shared_covariance_and_a_constant_feature() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let centres = [(0.0, 0.0), (3.0, 0.0), (0.0, 3.0)];
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..300 {
            let c = i % 3;
            let (a, b): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            // Correlated noise, and a constant third feature.
            rows.push(vec![centres[c].0 + a + 0.5 * b, centres[c].1 + b, 7.0]);
            labels.push(c);
        }
        let d = Dataset::new(&rows, &labels, 3).unwrap();
        let lda = Lda::fit(&d);
        let correct = (0..d.len())
            .filter(|&i| lda.predict(d.row(i)) == d.label(i))
            .count();
        assert!(correct > 280, "{correct}/300");
        assert_eq!(lda.predict(&[3.2, -0.1, 7.0]), 1);
        assert_eq!(lda.predict(&[0.1, 3.3, 7.0]), 2);
    }
}
