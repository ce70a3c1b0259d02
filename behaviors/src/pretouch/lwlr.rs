//! The forward sensor model o = C(s): locally weighted linear regression on the calibration
//! set (000 §IV-D, "Observation Model").
//!
//! "We use locally weighted linear regression on our scaled calibration data set to estimate
//! o given s … Each estimated point uses a plane derived from only the 8 closest actual data
//! points. Also, because extrapolation using locally weighted linear regression is extremely
//! poor, the estimated point is clipped to be no greater than the highest of those 8 values,
//! and no less than the lowest."
//!
//! Choices 000 leaves open, made here:
//! - *Nearest* is measured in calibration-grid units (each axis divided by its step), which
//!   makes the calibration grid isotropic; d in metres and angles in radians are otherwise
//!   incommensurable.
//! - The weights are a Gaussian kernel whose bandwidth is the distance to the farthest of the
//!   8 neighbours ([`Kernel::Gaussian`]), so nearer points count more and the fit needs no
//!   tuned bandwidth; [`Kernel::Uniform`] is plain least squares on the 8 points.
//! - The fit is a weighted least-squares plane o ≈ β₀ + βᵀ(x − x̄) about the neighbours'
//!   weighted centroid x̄, solved by SVD so that a direction the neighbours do not span gets
//!   zero slope; the estimate is the plane at the query, β₀ + βᵀ(q − x̄).
//! - The model works on 000's 1..100 scale ([`Reflectivity::normalise`] with the reference's
//!   own peak); an object's raw counts are the model scaled by its peak
//!   ([`Reflectivity::denormalise`]).
//!
//! Precomputation: [`ForwardModel::tabulate`] evaluates the model once at every node of a
//! [`PoseGrid`] into a [`ForwardTable`] of `f32` readings, which the belief filter
//! interpolates trilinearly. The table is reflectivity-independent (observations are
//! normalised instead), so one table serves every object.

use nalgebra::DMatrix;

use super::calibration::{CONSTELLATION_SENSORS, CalibrationSet, Readings, Reflectivity};
use super::pose_grid::{Axis, PoseGrid};
use super::surface_pose::SurfacePose;

/// Calibration points each local plane is fitted to (000 §IV-D: "only the 8 closest actual
/// data points").
pub const NEIGHBOURS: usize = 8;

/// Weights of the local fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// All neighbours weigh the same: ordinary least squares on the 8 nearest.
    Uniform,
    /// w = exp(−r² / 2h²), h the distance to the farthest of the 8 nearest.
    #[default]
    Gaussian,
}

/// A weighted least-squares plane through `(points[j], values[j][·])` evaluated at `query`
/// for each of the three sensors at once, each clipped to the range of its own values.
///
/// `points` are in any common units; `query` in the same. Returns the clipped estimates.
/// Fewer than 4 points, or points that do not span 3-D, still give an answer: the
/// minimum-norm plane (at worst the weighted mean).
pub fn local_plane_estimate(
    points: &[[f64; 3]],
    values: &[Readings],
    query: &[f64; 3],
    kernel: Kernel,
) -> Readings {
    let n = points.len().min(values.len());
    if n == 0 {
        return [0.0; CONSTELLATION_SENSORS];
    }
    let r2: Vec<f64> = points[..n]
        .iter()
        .map(|p| (0..3).map(|a| (p[a] - query[a]).powi(2)).sum())
        .collect();
    let h2 = r2.iter().copied().fold(0.0, f64::max).max(1e-300);
    let w: Vec<f64> = r2
        .iter()
        .map(|r2| match kernel {
            Kernel::Uniform => 1.0,
            Kernel::Gaussian => (-r2 / (2.0 * h2)).exp(),
        })
        .collect();
    // Centre on the weighted centroid x̄, where the intercept column is orthogonal to the
    // slope columns: a direction the neighbours do not span then gets zero slope (minimum
    // norm) without disturbing the intercept. The estimate is β₀ + βᵀ(q − x̄).
    let wsum: f64 = w.iter().sum();
    let mut centroid = [0.0; 3];
    for (p, wj) in points[..n].iter().zip(&w) {
        for c in 0..3 {
            centroid[c] += wj * p[c] / wsum;
        }
    }
    let mut a = DMatrix::<f64>::zeros(n, 4);
    let mut b = DMatrix::<f64>::zeros(n, CONSTELLATION_SENSORS);
    for j in 0..n {
        let sw = w[j].sqrt();
        a[(j, 0)] = sw;
        for c in 0..3 {
            a[(j, c + 1)] = sw * (points[j][c] - centroid[c]);
        }
        for s in 0..CONSTELLATION_SENSORS {
            b[(j, s)] = sw * values[j][s];
        }
    }
    let svd = a.svd(true, true);
    let eps = 1e-10 * svd.singular_values.max();
    let beta = svd
        .solve(&b, eps)
        .unwrap_or_else(|_| DMatrix::zeros(4, CONSTELLATION_SENSORS));
    let mut out = [0.0; CONSTELLATION_SENSORS];
    for (s, o) in out.iter_mut().enumerate() {
        let lo = values[..n]
            .iter()
            .map(|v| v[s])
            .fold(f64::INFINITY, f64::min);
        let hi = values[..n]
            .iter()
            .map(|v| v[s])
            .fold(f64::NEG_INFINITY, f64::max);
        let est = beta[(0, s)]
            + (0..3)
                .map(|c| beta[(c + 1, s)] * (query[c] - centroid[c]))
                .sum::<f64>();
        *o = if est.is_finite() {
            est.clamp(lo, hi)
        } else {
            0.5 * (lo + hi)
        };
    }
    out
}

/// The reference forward model: the calibration set on the 1..100 scale, queried by LWLR.
#[derive(Debug, Clone)]
pub struct ForwardModel {
    grid: PoseGrid,
    values: Vec<Readings>,
    kernel: Kernel,
    reference: Reflectivity,
}

impl ForwardModel {
    /// The model of a (validated) calibration set, with the default kernel.
    pub fn new(set: &CalibrationSet) -> Self {
        Self::with_kernel(set, Kernel::default())
    }

    /// The model with a chosen kernel.
    pub fn with_kernel(set: &CalibrationSet, kernel: Kernel) -> Self {
        let reference = Reflectivity::of_reference(set);
        let values = set
            .readings
            .iter()
            .map(|r| reference.normalise(r))
            .collect();
        Self {
            grid: set.grid,
            values,
            kernel,
            reference,
        }
    }

    /// The calibration grid.
    pub fn calibration_grid(&self) -> &PoseGrid {
        &self.grid
    }

    /// The reference surface's reflectivity (its calibration peak).
    pub fn reference(&self) -> Reflectivity {
        self.reference
    }

    /// The 8 calibration nodes nearest to `s` in grid units, nearest first (ties by node
    /// index), as (flat index, squared distance).
    ///
    /// Inside the grid the 8 nearest are always among the 4 × 4 × 4 nodes around the cell
    /// holding `s` (the cell's corners are within √3 of `s`, every node outside the block is
    /// at least 2 away along some axis), so only those are searched; outside it, all are.
    pub fn nearest(&self, s: &SurfacePose) -> [(usize, f64); NEIGHBOURS] {
        let u = self.grid.coordinates(s);
        let axes = [&self.grid.d, &self.grid.x_rot, &self.grid.z_rot];
        let inside = (0..3).all(|a| u[a] >= 0.0 && u[a] <= (axes[a].count - 1) as f64);
        let mut best = [(usize::MAX, f64::INFINITY); NEIGHBOURS];
        let mut consider = |idx: usize, i: usize, j: usize, k: usize| {
            let r2 =
                (i as f64 - u[0]).powi(2) + (j as f64 - u[1]).powi(2) + (k as f64 - u[2]).powi(2);
            insert_nearest(&mut best, idx, r2);
        };
        if inside && u.iter().all(|v| v.is_finite()) {
            let range = |a: usize| {
                let lo = (u[a].floor() as usize).min(axes[a].count - 2);
                lo.saturating_sub(1)..(lo + 3).min(axes[a].count)
            };
            for j in range(1) {
                for k in range(2) {
                    for i in range(0) {
                        consider(self.grid.index(i, j, k), i, j, k);
                    }
                }
            }
        } else {
            for idx in 0..self.grid.len() {
                let (i, j, k) = self.grid.node(idx);
                consider(idx, i, j, k);
            }
        }
        best
    }

    /// C(s) on the 1..100 scale of the reference surface (000 §IV-D).
    pub fn predict(&self, s: &SurfacePose) -> Readings {
        let near = self.nearest(s);
        let mut points = [[0.0; 3]; NEIGHBOURS];
        let mut values = [[0.0; CONSTELLATION_SENSORS]; NEIGHBOURS];
        let mut n = 0;
        for &(idx, _) in near.iter().filter(|(idx, _)| *idx != usize::MAX) {
            let (i, j, k) = self.grid.node(idx);
            points[n] = [i as f64, j as f64, k as f64];
            values[n] = self.values[idx];
            n += 1;
        }
        let q = self.grid.coordinates(s);
        let q = if q.iter().all(|v| v.is_finite()) {
            q
        } else {
            [0.0; 3]
        };
        local_plane_estimate(&points[..n], &values[..n], &q, self.kernel)
    }

    /// C(s) in an object's raw counts: the reference model scaled by its peak value.
    pub fn predict_raw(&self, s: &SurfacePose, object: &Reflectivity) -> Readings {
        object.denormalise(&self.predict(s))
    }

    /// Evaluate the model once at every node of `grid`.
    pub fn tabulate(&self, grid: PoseGrid) -> ForwardTable {
        let nd = grid.d.count;
        let mut values = vec![0.0f32; CONSTELLATION_SENSORS * grid.len()];
        for (n, row) in values
            .chunks_exact_mut(CONSTELLATION_SENSORS * nd)
            .enumerate()
        {
            for i in 0..nd {
                let r = self.predict(&grid.pose_at(n * nd + i));
                for s in 0..CONSTELLATION_SENSORS {
                    row[s * nd + i] = r[s] as f32;
                }
            }
        }
        ForwardTable { grid, values }
    }

    /// The table grid a belief filter over `belief` needs: the calibration set's domain (a
    /// moving finger sees surface poses outside the belief grid, 000 §III-A: "wide, because
    /// fingers curl"), sampled at least as finely as the belief grid on each axis.
    pub fn table_grid_for(&self, belief: &PoseGrid) -> PoseGrid {
        let fit = |cal: &Axis, bel: &Axis| {
            let span = cal.max - cal.min;
            let count = ((span / bel.step()).ceil() as usize + 1).clamp(2, 1024);
            Axis {
                min: cal.min,
                max: cal.max,
                count,
            }
        };
        PoseGrid {
            d: fit(&self.grid.d, &belief.d),
            x_rot: fit(&self.grid.x_rot, &belief.x_rot),
            z_rot: fit(&self.grid.z_rot, &belief.z_rot),
        }
    }
}

fn insert_nearest(best: &mut [(usize, f64); NEIGHBOURS], idx: usize, r2: f64) {
    let worse = |a: (usize, f64), b: (usize, f64)| a.1 > b.1 || (a.1 == b.1 && a.0 > b.0);
    if !worse(best[NEIGHBOURS - 1], (idx, r2)) {
        return;
    }
    let mut p = NEIGHBOURS - 1;
    best[p] = (idx, r2);
    while p > 0 && worse(best[p - 1], best[p]) {
        best.swap(p - 1, p);
        p -= 1;
    }
}

/// The forward model precomputed at every node of a grid, `f32` per sensor.
///
/// Layout: one *row* per orientation (x_rot_j, z_rot_k), rows in grid order; within a row,
/// sensor 1's readings at every distance, then sensor 2's, then sensor 3's
/// (`[(j·n_z + k)][sensor][i]`). A row is one contiguous run the belief update blends with
/// vector instructions, and each sensor's distance profile is contiguous within it.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardTable {
    grid: PoseGrid,
    values: Vec<f32>,
}

impl ForwardTable {
    /// The grid the table was computed on.
    pub fn grid(&self) -> &PoseGrid {
        &self.grid
    }

    /// Readings of sensors 1–3 at node `index` (grid order).
    pub fn value(&self, index: usize) -> [f32; CONSTELLATION_SENSORS] {
        let nd = self.grid.d.count;
        let (row, i) = (index / nd, index % nd);
        let base = row * CONSTELLATION_SENSORS * nd;
        std::array::from_fn(|s| self.values[base + s * nd + i])
    }

    /// The row of orientation node (j, k): `CONSTELLATION_SENSORS × d.count` readings,
    /// sensor-major (type docs).
    pub fn row(&self, j: usize, k: usize) -> &[f32] {
        let len = CONSTELLATION_SENSORS * self.grid.d.count;
        let start = (j * self.grid.z_rot.count + k) * len;
        &self.values[start..start + len]
    }

    /// Trilinear interpolation of the table at `s`, each coordinate clamped to the grid
    /// (constant extrapolation, in the spirit of 000's clipping).
    pub fn lookup(&self, s: &SurfacePose) -> Readings {
        let g = &self.grid;
        let (i, fd) = g.d.locate(s.d);
        let (j, fx) = g.x_rot.locate(s.x_rot);
        let (k, fz) = g.z_rot.locate(s.z_rot);
        let mut out = [0.0; CONSTELLATION_SENSORS];
        for (dj, wx) in [(0, 1.0 - fx), (1, fx)] {
            for (dk, wz) in [(0, 1.0 - fz), (1, fz)] {
                for (di, wd) in [(0, 1.0 - fd), (1, fd)] {
                    let v = self.value(g.index(i + di, j + dj, k + dk));
                    let w = wx * wz * wd;
                    for s in 0..CONSTELLATION_SENSORS {
                        out[s] += w * v[s] as f64;
                    }
                }
            }
        }
        out
    }

    /// Memory held by the table (bytes) (values plus the struct itself).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>() + std::mem::size_of_val(self.values.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cube() -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for u in [0.0, 1.0] {
            for w in [0.0, 1.0] {
                for x in [0.0, 1.0] {
                    v.push([x, u, w]);
                }
            }
        }
        v
    }

    #[test]
    fn a_linear_field_is_reproduced_exactly_with_either_kernel() {
        // o = 2 + 3a − b + 0.5c on the cube's corners: the plane fits exactly, so the
        // estimate at (0.3, 0.6, 0.9) is 2 + 0.9 − 0.6 + 0.45 = 2.75 whatever the weights.
        let pts = cube();
        let vals: Vec<Readings> = pts
            .iter()
            .map(|p| {
                let o = 2.0 + 3.0 * p[0] - p[1] + 0.5 * p[2];
                [o, 2.0 * o, -o]
            })
            .collect();
        for kernel in [Kernel::Uniform, Kernel::Gaussian] {
            let e = local_plane_estimate(&pts, &vals, &[0.3, 0.6, 0.9], kernel);
            assert!((e[0] - 2.75).abs() < 1e-12, "{kernel:?}: {e:?}");
            assert!((e[1] - 5.5).abs() < 1e-12);
            assert!((e[2] + 2.75).abs() < 1e-12);
        }
    }

    #[test]
    fn uniform_fit_of_a_single_lit_corner_matches_the_hand_computed_plane() {
        // o = a·b·c on the unit cube's corners: only (1,1,1) reads 1. With equal weights the
        // centred design is orthogonal (each coordinate ±½ about its mean ½), so
        //   β₀(at the centroid) = mean o = 1/8,
        //   β_a = Σ(a−½)·o / Σ(a−½)² = (½·1) / (8·¼) = ¼, and likewise β_b = β_c = ¼.
        // The plane is o(q) = 1/8 + ¼[(q_a−½) + (q_b−½) + (q_c−½)].
        let pts = cube();
        let vals: Vec<Readings> = pts
            .iter()
            .map(|p| {
                let o = p[0] * p[1] * p[2];
                [o, o, o]
            })
            .collect();
        let at = |q: [f64; 3]| local_plane_estimate(&pts, &vals, &q, Kernel::Uniform)[0];
        // Centre: 1/8.
        assert!((at([0.5, 0.5, 0.5]) - 0.125).abs() < 1e-12);
        // (0.75, 0.75, 0.75): 1/8 + ¼·0.75 = 0.3125.
        assert!((at([0.75, 0.75, 0.75]) - 0.3125).abs() < 1e-12);
        // (1, 1, 1): 1/8 + ¼·1.5 = 0.5, inside [0, 1]: not clipped (the plane misses the
        // corner's true 1).
        assert!((at([1.0, 1.0, 1.0]) - 0.5).abs() < 1e-12);
        // (1, 0.2, 0.5): 1/8 + ¼(0.5 − 0.3 + 0) = 0.175.
        assert!((at([1.0, 0.2, 0.5]) - 0.175).abs() < 1e-12);
    }

    #[test]
    fn extrapolation_is_clipped_to_the_neighbours_range() {
        // Same plane as above. At (−0.5, −0.5, −0.5): 1/8 + ¼(−3) = −0.625 → clipped to the
        // lowest of the 8 values, 0. At (2, 2, 2): 1/8 + ¼·4.5 = 1.25 → clipped to 1.
        let pts = cube();
        let vals: Vec<Readings> = pts
            .iter()
            .map(|p| {
                let o = p[0] * p[1] * p[2];
                [o, 10.0 + o, 0.0]
            })
            .collect();
        let lo = local_plane_estimate(&pts, &vals, &[-0.5, -0.5, -0.5], Kernel::Uniform);
        let hi = local_plane_estimate(&pts, &vals, &[2.0, 2.0, 2.0], Kernel::Uniform);
        assert_eq!(lo, [0.0, 10.0, 0.0]);
        assert_eq!(hi, [1.0, 11.0, 0.0]);
    }

    #[test]
    fn gaussian_weights_pull_the_plane_towards_the_nearer_points() {
        // Query at a corner of the single-lit-corner cube. Its own distance is 0 (weight 1),
        // the three edge neighbours 1 (e^(−1/6)), face diagonals √2 (e^(−1/3)) and the far
        // corner √3 (e^(−1/2)). Independent check: solve the weighted normal equations
        // XᵀWX β = XᵀWy directly (LU), not by SVD as the implementation does.
        let pts = cube();
        let vals: Vec<Readings> = pts
            .iter()
            .map(|p| {
                let o = p[0] * p[1] * p[2];
                [o, o, o]
            })
            .collect();
        let q = [1.0, 1.0, 1.0];
        let mut xtwx = nalgebra::Matrix4::<f64>::zeros();
        let mut xtwy = nalgebra::Vector4::zeros();
        for (p, v) in pts.iter().zip(&vals) {
            let r2: f64 = (0..3).map(|a| (p[a] - q[a]).powi(2)).sum();
            let w = (-r2 / (2.0 * 3.0)).exp(); // h² = 3, the far corner
            let x = nalgebra::Vector4::new(1.0, p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            xtwx += w * x * x.transpose();
            xtwy += w * x * v[0];
        }
        let beta = xtwx.lu().solve(&xtwy).unwrap();
        let e = local_plane_estimate(&pts, &vals, &q, Kernel::Gaussian)[0];
        assert!(
            (e - beta[0].clamp(0.0, 1.0)).abs() < 1e-12,
            "{e} vs {}",
            beta[0]
        );
        // Weighting the lit corner most lifts the estimate above the uniform fit's 0.5.
        assert!(e > 0.5, "{e}");
    }

    #[test]
    fn a_flat_neighbourhood_gives_the_minimum_norm_plane() {
        // All points in the plane c = 0: the c-slope is undetermined; the estimate at
        // (0.5, 0.5, 3) is the in-plane fit at (0.5, 0.5): for o = a + b, 1.
        let pts: Vec<[f64; 3]> = cube().into_iter().filter(|p| p[2] == 0.0).collect();
        let vals: Vec<Readings> = pts.iter().map(|p| [p[0] + p[1]; 3]).collect();
        let e = local_plane_estimate(&pts, &vals, &[0.5, 0.5, 3.0], Kernel::Uniform);
        assert!((e[0] - 1.0).abs() < 1e-9, "{e:?}");
        assert_eq!(
            local_plane_estimate(&[], &[], &[0.0; 3], Kernel::Uniform),
            [0.0; 3]
        );
    }

    fn calib(grid: PoseGrid, f: impl Fn(&SurfacePose) -> f64) -> CalibrationSet {
        CalibrationSet::record("test", grid, |s| {
            let o = f(s);
            [o, 0.5 * o, 0.25 * o]
        })
        .unwrap()
    }

    fn grid(nd: usize, na: usize) -> PoseGrid {
        PoseGrid::new(
            Axis::new(0.0, 0.03, nd).unwrap(),
            Axis::new(-1.0, 1.0, na).unwrap(),
            Axis::new(-1.0, 1.0, na).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn nearest_neighbours_match_a_brute_force_search() {
        let set = calib(grid(7, 6), |s| s.d + 1.0);
        let model = ForwardModel::new(&set);
        let g = set.grid;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            // Mostly inside, sometimes outside the grid.
            let s = SurfacePose::new(
                rng.random_range(-0.01..0.04),
                rng.random_range(-1.4..1.4),
                rng.random_range(-1.4..1.4),
            );
            let u = g.coordinates(&s);
            let mut all: Vec<(usize, f64)> = (0..g.len())
                .map(|n| {
                    let (i, j, k) = g.node(n);
                    let r2 = (i as f64 - u[0]).powi(2)
                        + (j as f64 - u[1]).powi(2)
                        + (k as f64 - u[2]).powi(2);
                    (n, r2)
                })
                .collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let near = model.nearest(&s);
            assert_eq!(near.to_vec(), all[..NEIGHBOURS].to_vec(), "at {s:?}");
        }
    }

    #[test]
    fn the_model_reproduces_calibration_nodes_of_a_smooth_field_closely() {
        // A field linear in grid units is fitted exactly anywhere inside the grid.
        let g = grid(7, 6);
        let set = calib(g, |s| {
            900.0 - 20000.0 * s.d + 100.0 * s.x_rot - 50.0 * s.z_rot
        });
        let model = ForwardModel::new(&set);
        let reference = model.reference();
        assert_eq!(reference.peak, set.peak());
        let s = SurfacePose::new(0.0123, 0.31, -0.47);
        let raw = 900.0 - 20000.0 * s.d + 100.0 * s.x_rot - 50.0 * s.z_rot;
        let expected = reference.normalise(&[raw, 0.5 * raw, 0.25 * raw]);
        let got = model.predict(&s);
        for c in 0..3 {
            assert!(
                (got[c] - expected[c]).abs() < 1e-9,
                "{got:?} vs {expected:?}"
            );
        }
        // Scaled to an object half as bright, the raw prediction halves.
        let half = Reflectivity::from_peak(reference.peak / 2.0).unwrap();
        let r = model.predict_raw(&s, &half);
        assert!((r[0] - raw / 2.0).abs() < 1e-9);
    }

    #[test]
    fn the_table_equals_the_model_at_its_nodes_and_interpolates_between() {
        let g = grid(7, 6);
        let set = calib(g, |s| {
            50.0 + 800.0 * (-s.d / 0.01).exp() * s.x_rot.cos() * s.z_rot.cos()
        });
        let model = ForwardModel::new(&set);
        let table_grid = PoseGrid::new(
            Axis::new(0.0, 0.03, 13).unwrap(),
            Axis::new(-1.0, 1.0, 11).unwrap(),
            Axis::new(-1.0, 1.0, 9).unwrap(),
        )
        .unwrap();
        let table = model.tabulate(table_grid);
        // Node (i, j, k)'s readings sit in row (j, k) at s · 13 + i.
        let row = table.row(4, 5);
        let v = table.value(table_grid.index(3, 4, 5));
        assert_eq!([row[3], row[13 + 3], row[26 + 3]], v);
        for n in [0, 17, 500, 13 * 11 * 9 - 1] {
            let s = table_grid.pose_at(n);
            let t = table.lookup(&s);
            let m = model.predict(&s);
            for c in 0..3 {
                assert!((t[c] - m[c]).abs() < 1e-4, "node {n}: {t:?} vs {m:?}");
            }
        }
        // Midway between two d-nodes the table returns their mean.
        let a = table_grid.pose(3, 4, 5);
        let b = table_grid.pose(4, 4, 5);
        let mid = SurfacePose::new(0.5 * (a.d + b.d), a.x_rot, a.z_rot);
        let (ta, tb, tm) = (table.lookup(&a), table.lookup(&b), table.lookup(&mid));
        assert!((tm[0] - 0.5 * (ta[0] + tb[0])).abs() < 1e-4);
        // 13·11·9 nodes × 3 sensors × 4 bytes, plus the struct.
        assert_eq!(
            table.memory_bytes(),
            13 * 11 * 9 * 12 + std::mem::size_of::<ForwardTable>()
        );
    }

    #[test]
    fn the_table_grid_covers_the_calibration_domain_at_belief_resolution() {
        let set = calib(grid(7, 6), |s| s.d + 1.0);
        let model = ForwardModel::new(&set);
        let tg = model.table_grid_for(&PoseGrid::default_belief());
        assert_eq!((tg.d.min, tg.d.max), (0.0, 0.03));
        assert!(tg.d.step() <= 0.002 + 1e-12, "{}", tg.d.step());
        assert!(tg.x_rot.step() <= 5f64.to_radians() + 1e-12);
        assert_eq!(tg.d.count, 16); // 30 mm / 2 mm = 15 steps
    }
}
