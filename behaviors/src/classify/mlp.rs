//! A small neural network, one of 002's baselines (Table 5: "a single hidden layer with
//! fifteen hidden units"): standardised inputs, tanh hidden units, softmax outputs,
//! cross-entropy with a little weight decay, trained full-batch by Adam from a seeded
//! initialisation. 002 trained with Levenberg–Marquardt; Adam reaches the same kind of
//! minimum on problems this small and needs no Jacobian. Written here rather than taken from
//! a deep-learning crate (burn, candle): a few dozen lines on nalgebra against a large
//! dependency.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dataset::Dataset;
use super::standardise::Standardiser;

/// How the network is trained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlpConfig {
    pub hidden: usize,
    pub epochs: usize,
    pub learning_rate: f64,
    pub weight_decay: f64,
    pub seed: u64,
}

impl Default for MlpConfig {
    /// 002's 15 hidden units; 1500 Adam steps at 0.01, weight decay 10⁻⁴.
    fn default() -> Self {
        Self {
            hidden: 15,
            epochs: 1500,
            learning_rate: 0.01,
            weight_decay: 1e-4,
            seed: 1,
        }
    }
}

/// A trained network.
#[derive(Debug, Clone)]
pub struct Mlp {
    scaling: Standardiser,
    w1: DMatrix<f64>,
    b1: DVector<f64>,
    w2: DMatrix<f64>,
    b2: DVector<f64>,
}

/// Adam's running moments of one parameter block.
struct Moments {
    m: DMatrix<f64>,
    v: DMatrix<f64>,
}

impl Moments {
    fn new(r: usize, c: usize) -> Self {
        Self {
            m: DMatrix::zeros(r, c),
            v: DMatrix::zeros(r, c),
        }
    }

    /// One Adam step of `param` along `grad` at step `t` (from 1).
    fn step(&mut self, param: &mut DMatrix<f64>, grad: &DMatrix<f64>, t: i32, lr: f64) {
        let (b1, b2, eps) = (0.9, 0.999, 1e-8);
        self.m = &self.m * b1 + grad * (1.0 - b1);
        self.v = &self.v * b2 + grad.component_mul(grad) * (1.0 - b2);
        let (c1, c2) = (1.0 - b1.powi(t), 1.0 - b2.powi(t));
        for ((p, m), v) in param.iter_mut().zip(self.m.iter()).zip(self.v.iter()) {
            *p -= lr * (m / c1) / ((v / c2).sqrt() + eps);
        }
    }
}

impl Mlp {
    /// Trains a network on `data`.
    pub fn fit(data: &Dataset, config: &MlpConfig) -> Self {
        let scaling = Standardiser::fit(data);
        let x = scaling.matrix(data); // n × p
        let (n, p, k, h) = (data.len(), data.features(), data.classes(), config.hidden);
        let mut y = DMatrix::zeros(n, k);
        for i in 0..n {
            y[(i, data.label(i))] = 1.0;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut glorot = |r: usize, c: usize| {
            let a = (6.0 / (r + c) as f64).sqrt();
            DMatrix::from_fn(r, c, |_, _| rng.random_range(-a..a))
        };
        let mut w1 = glorot(p, h);
        let mut w2 = glorot(h, k);
        let mut b1 = DMatrix::zeros(1, h);
        let mut b2 = DMatrix::zeros(1, k);
        let (mut mw1, mut mw2, mut mb1, mut mb2) = (
            Moments::new(p, h),
            Moments::new(h, k),
            Moments::new(1, h),
            Moments::new(1, k),
        );
        let ones = DMatrix::from_element(n, 1, 1.0);
        for t in 1..=config.epochs {
            let a1 = (&x * &w1 + &ones * &b1).map(f64::tanh);
            let z2 = &a1 * &w2 + &ones * &b2;
            let probs = softmax_rows(&z2);
            let d2 = (probs - &y) / n as f64; // n × k
            let gw2 = a1.transpose() * &d2 + &w2 * config.weight_decay;
            let gb2 = ones.transpose() * &d2;
            let d1 = (&d2 * w2.transpose()).component_mul(&a1.map(|a| 1.0 - a * a));
            let gw1 = x.transpose() * &d1 + &w1 * config.weight_decay;
            let gb1 = ones.transpose() * &d1;
            let lr = config.learning_rate;
            mw1.step(&mut w1, &gw1, t as i32, lr);
            mw2.step(&mut w2, &gw2, t as i32, lr);
            mb1.step(&mut b1, &gb1, t as i32, lr);
            mb2.step(&mut b2, &gb2, t as i32, lr);
        }
        Self {
            scaling,
            w1,
            b1: b1.row(0).transpose(),
            w2,
            b2: b2.row(0).transpose(),
        }
    }

    /// The class of highest output for `row`.
    pub fn predict(&self, row: &[f64]) -> usize {
        let x = self.scaling.row(row);
        let a1 = (self.w1.transpose() * x + &self.b1).map(f64::tanh);
        let z = self.w2.transpose() * a1 + &self.b2;
        z.argmax().0
    }
}

/// Each row's softmax.
fn softmax_rows(z: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = z.clone();
    for mut row in out.row_iter_mut() {
        let top = row.max();
        row.iter_mut().for_each(|v| *v = (*v - top).exp());
        let sum: f64 = row.sum();
        row.iter_mut().for_each(|v| *v /= sum);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_learns_a_problem_no_line_separates() {
        // Two rings: class 0 inside radius 1, class 1 between 2 and 3.
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for i in 0..200 {
            let c = i % 2;
            let r = if c == 0 {
                rng.random_range(0.0..1.0)
            } else {
                rng.random_range(2.0..3.0)
            };
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            rows.push(vec![r * a.cos(), r * a.sin()]);
            labels.push(c);
        }
        let d = Dataset::new(&rows, &labels, 2).unwrap();
        let net = Mlp::fit(&d, &MlpConfig::default());
        let correct = (0..d.len())
            .filter(|&i| net.predict(d.row(i)) == d.label(i))
            .count();
        assert!(correct >= 195, "{correct}/200");
        assert_eq!(net.predict(&[0.1, -0.2]), 0);
        assert_eq!(net.predict(&[-2.5, 0.3]), 1);
    }
}
