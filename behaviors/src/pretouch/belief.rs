//! The belief-state filter over one finger's surface pose (000 §IV-C and §IV-E).
//!
//! "For each finger, let S be the set of all possible states s_t … we will track the belief
//! state b_t = P(s_0 | o_1…o_t, a_1…a_t), the probability distribution over all possible
//! surface poses in S seen at the first time step, given all observations and hand poses
//! since." The object is static and locally planar, so each candidate s_0 fixes what the
//! finger sees at every later pose a_t; the update (000 eq. 2) is
//!
//!   b_t(s_0) ∝ P(o_t | a_t, s_0) · b_{t−1}(s_0),
//!
//! with the observation model P(o_t | a_t, s_0) = N(o_t − C(s_t); 0, σ²I) (000 §IV-D), where
//! s_t is s_0 mapped through the hand's motion from a_0 to a_t (the *motion update*,
//! [`SurfacePose::seen_from`]) and C the forward model (`lwlr`, precomputed as a
//! [`ForwardTable`]). The prior is uniform; the estimate is the expectation (000 eq. 3),
//! reported with its spread (standard deviation per axis) as a confidence.
//!
//! Implementation, for one update of a 20 × 31 × 31 grid to run in well under 100 µs
//! (figures in the `pretouch` module docs, `# Cost`):
//! - the belief is kept as log-probabilities (`f32`), so an update is an addition, not a
//!   product and an exponential; it is re-based by the previous maximum each update, so the
//!   values stay bounded however long the filter runs;
//! - the motion mapping is done once per orientation (31 × 31), not per state: for a fixed
//!   normal, the seen orientation (hence the table cell and angular weights) is the same for
//!   every d_0, and the seen distance is affine in it (d_t = a·d_0 + b), so the 20 distances
//!   walk the table along a straight line; the mapping of 64 orientations at a time is one
//!   branch-free pass (the rotation, two atan2, a and b), vectorised across orientations;
//! - per orientation the four table rows around the seen orientation are blended once
//!   (bilinear in the angles) into the errors o − C at each table distance, and their
//!   squares and neighbour products; each state then needs three gathered values (the
//!   interpolated squared error is exact in them), eight states per AVX2 instruction;
//! - the update keeps each orientation's largest log-belief, so the estimate skips whole
//!   orientations, and counts single states as zero, more than [`NEGLIGIBLE_LOG`] below the
//!   most probable state (negligible: e^−30 ≈ 10⁻¹³); the update itself skips nothing, so
//!   evidence for such states keeps accumulating and they come back if it favours them;
//! - with AVX2 and FMA (checked at run time, the workspace builds for baseline x86-64) the
//!   update's per-orientation work runs explicitly vectorised code (`std::arch`) with the
//!   same arithmetic as the portable path, up to rounding (a test compares both, and both
//!   against a state-by-state `f64` filter), and the estimate is compiled for AVX2;
//! - all buffers are allocated when the filter is made; `update` allocates nothing.
//!
//! "It is also simple to place a higher weight on new data, to make the adjustment faster"
//! (000 §IV-C, footnote 4): [`BeliefParams::forgetting`] γ < 1 discounts old evidence,
//! log b_t = γ · log b_{t−1} + log P(o_t | …).

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use super::calibration::{CONSTELLATION_SENSORS, NORMALISED_FLOOR, Readings};
use super::lwlr::ForwardTable;
use super::pose_grid::PoseGrid;
#[cfg(doc)]
use super::surface_pose::fast_atan2;
use super::surface_pose::{MIN_VISIBLE_COS, SurfacePose, surface_normal};

/// Standard deviation σ of the observation model on the 1..100 scale (000 §IV-D: "σ was set
/// to be 25, since we expect significant deviations from our model values").
pub const OBSERVATION_SIGMA: f64 = 25.0;

/// States whose log-belief is more than this many nats below the largest count as probability
/// zero in [`BeliefFilter::estimate`] and [`BeliefFilter::probabilities`] (e^−30 ≈ 10⁻¹³:
/// even all 19 220 states of the default grid that far down weigh less than 2·10⁻⁹ of the
/// most probable one, below the `f32` rounding of the log-belief itself). The update still
/// accumulates evidence for them, so they come back if later observations favour them.
pub const NEGLIGIBLE_LOG: f32 = 30.0;

/// Tuning of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefParams {
    /// σ of the Gaussian observation model, 1..100 scale.
    pub sigma: f64,
    /// γ ∈ (0, 1]: weight of old evidence per update (1 = plain Bayes, 000 eq. 2).
    pub forgetting: f64,
}

impl Default for BeliefParams {
    fn default() -> Self {
        Self {
            sigma: OBSERVATION_SIGMA,
            forgetting: 1.0,
        }
    }
}

/// Why the filter could not be made or updated.
#[derive(Debug, Clone, PartialEq)]
pub enum BeliefError {
    /// The parameters or grid are unusable.
    Config(String),
    /// An observation or pose was not finite; the belief is unchanged.
    BadInput(String),
}

impl std::fmt::Display for BeliefError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Config(m) => write!(f, "belief filter: {m}"),
            Self::BadInput(m) => write!(f, "belief update skipped: {m}"),
        }
    }
}

impl std::error::Error for BeliefError {}

/// The expected surface pose and its spread, in the reference pad frame (the finger's pad
/// frame at the first observation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefEstimate {
    /// E\[s_0\] (000 eq. 3).
    pub mean: SurfacePose,
    /// Standard deviation of each component of s_0 under the belief.
    pub spread: SurfacePose,
    /// The most probable grid state.
    pub mode: SurfacePose,
    /// Observations combined so far.
    pub updates: u64,
}

/// The cell of grid coordinate `u` on an axis of `cells` cells, and the fraction into it,
/// clamped to the axis (NaN goes to the first node).
#[inline]
fn cell(u: f64, cells: usize) -> (usize, f32) {
    // `max` returns the other operand for a NaN: the first node.
    let u = u.max(0.0).min(cells as f64);
    let i = (u as u32 as usize).min(cells - 1);
    (i, (u - i as f64) as f32)
}

/// atan2(y, x) for x > 0, exactly as [`fast_atan2`] computes it there (same operations, same
/// result), but with selects instead of branches: the orientations' octants alternate in no
/// order the branch predictor could learn.
#[inline(always)]
fn atan2_right_half(y: f64, x: f64) -> f64 {
    let ay = y.abs();
    let swap = ay > x;
    let (num, den) = if swap { (x, ay) } else { (ay, x) };
    let a = num / den;
    let s = a * a;
    let mut r = ((((-0.011_721_200_9 * s + 0.052_653_332_9) * s - 0.116_432_957_6) * s
        + 0.193_543_546_6)
        * s
        - 0.332_623_397_8)
        * s
        + 0.999_977_255_3;
    r *= a;
    let r = if swap {
        std::f64::consts::FRAC_PI_2 - r
    } else {
        r
    };
    if y < 0.0 { -r } else { r }
}

/// The largest of `v` (−∞ when empty), in eight independent lanes (vectorised).
#[inline(always)]
fn max_of(v: &[f32]) -> f32 {
    let mut m = [f32::NEG_INFINITY; 8];
    let mut chunks = v.chunks_exact(8);
    for c in &mut chunks {
        for k in 0..8 {
            m[k] = if c[k] > m[k] { c[k] } else { m[k] };
        }
    }
    for (k, &x) in chunks.remainder().iter().enumerate() {
        m[k] = if x > m[k] { x } else { m[k] };
    }
    m.into_iter()
        .fold(f32::NEG_INFINITY, |a, b| if b > a { b } else { a })
}

/// e^t for t ∈ [−[`NEGLIGIBLE_LOG`] − 1, 0], branch-free so a loop of them vectorises:
/// Cody–Waite reduction by ln 2 and Cephes' `expf` polynomial, relative error below 3·10⁻⁷
/// (a test checks), less than the rounding of the `f32` log-belief it is applied to.
/// Exactly 1 at t = 0.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' coefficients as published
fn exp_small(t: f32) -> f32 {
    // Round to nearest (even) by adding and subtracting 1.5·2²³ (|t·log₂e| < 2²²): plain
    // arithmetic, which vectorises on every x86-64 (a rounding instruction needs SSE4.1).
    const ROUND: f32 = 12_582_912.0;
    let n = (t * std::f32::consts::LOG2_E + ROUND) - ROUND;
    let r = t - n * 0.693_359_375;
    let r = r - n * -2.121_944_4e-4;
    let p = ((((1.987_569_15e-4 * r + 1.398_199_950_7e-3) * r + 8.333_451_907_3e-3) * r
        + 4.166_579_589_4e-2)
        * r
        + 1.666_666_545_9e-1)
        * r
        + 5.000_000_120_1e-1;
    let e = p * r * r + r + 1.0;
    e * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// The unnormalised probability e^(l − max) of a log-belief `l`, zero when it is more than
/// [`NEGLIGIBLE_LOG`] below the largest `max`.
#[inline(always)]
fn weight(l: f32, max: f32) -> f32 {
    let t = l - max;
    if t >= -NEGLIGIBLE_LOG {
        exp_small(t)
    } else {
        0.0
    }
}

/// The distance loop of one orientation ([`BeliefFilter::accumulate`]), eight states at a
/// time: u_i = u_0 + i·du clamped to [0, last], the interpolated squared error gathered from
/// `err_sq` and `err_cross` at ⌊u_i⌋, and l_i ← γ(l_i − shift) − ll_i/2σ²; returns the largest
/// new l_i. `k` = [u_0, du, last, γ, shift, −1/2σ²]. The same arithmetic as the scalar loop
/// there, up to rounding (fused multiply-adds).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn distances_avx2_fma(l: &mut [f32], err_sq: &[f32], err_cross: &[f32], k: [f32; 6]) -> f32 {
    use std::arch::x86_64::*;
    let [u0, du, last, gamma, shift, neg_inv_two_var] = k;
    let tnd = err_sq.len();
    // Every gathered index is in 0..=tnd − 2 (clamped below), so all three gathers stay
    // inside their slices.
    assert!(tnd >= 2 && err_cross.len() >= tnd - 1 && tnd <= i32::MAX as usize);
    let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let lane_i = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let (vu0, vdu, vlast) = (_mm256_set1_ps(u0), _mm256_set1_ps(du), _mm256_set1_ps(last));
    let (zero, one, two) = (
        _mm256_setzero_ps(),
        _mm256_set1_ps(1.0),
        _mm256_set1_ps(2.0),
    );
    let (vgamma, vshift) = (_mm256_set1_ps(gamma), _mm256_set1_ps(shift));
    let vk = _mm256_set1_ps(neg_inv_two_var);
    let top = _mm256_set1_epi32(tnd as i32 - 2);
    let neg_inf = _mm256_set1_ps(f32::NEG_INFINITY);
    let mut vmax = neg_inf;
    let n = l.len();
    let mut i = 0;
    while i < n {
        let idx = _mm256_add_ps(_mm256_set1_ps(i as f32), lane);
        // max(u, 0) first: a NaN u becomes 0 (maxps returns its second operand then).
        let u = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(vdu, idx, vu0), zero), vlast);
        let i0 = _mm256_min_epi32(_mm256_cvttps_epi32(u), top);
        let f = _mm256_sub_ps(u, _mm256_cvtepi32_ps(i0));
        let g = _mm256_sub_ps(one, f);
        // SAFETY: indices in 0..=tnd − 2 (asserted above): err_sq[i0], err_sq[i0 + 1] and
        // err_cross[i0] are all in bounds.
        let (q0, q1, qc) = unsafe {
            (
                _mm256_i32gather_ps::<4>(err_sq.as_ptr(), i0),
                _mm256_i32gather_ps::<4>(err_sq.as_ptr().add(1), i0),
                _mm256_i32gather_ps::<4>(err_cross.as_ptr(), i0),
            )
        };
        let ll = _mm256_fmadd_ps(
            _mm256_mul_ps(g, g),
            q0,
            _mm256_fmadd_ps(
                _mm256_mul_ps(two, _mm256_mul_ps(f, g)),
                qc,
                _mm256_mul_ps(_mm256_mul_ps(f, f), q1),
            ),
        );
        let p = l[i..].as_mut_ptr();
        if n - i >= 8 {
            // SAFETY: l[i..i + 8] is in bounds.
            unsafe {
                let old = _mm256_loadu_ps(p);
                let new =
                    _mm256_fmadd_ps(vk, ll, _mm256_mul_ps(vgamma, _mm256_sub_ps(old, vshift)));
                _mm256_storeu_ps(p, new);
                vmax = _mm256_max_ps(vmax, new);
            }
        } else {
            let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32((n - i) as i32), lane_i);
            // SAFETY: the mask selects exactly l[i..n].
            unsafe {
                let old = _mm256_maskload_ps(p, mask);
                let new =
                    _mm256_fmadd_ps(vk, ll, _mm256_mul_ps(vgamma, _mm256_sub_ps(old, vshift)));
                _mm256_maskstore_ps(p, mask, new);
                vmax = _mm256_max_ps(
                    vmax,
                    _mm256_blendv_ps(neg_inf, new, _mm256_castsi256_ps(mask)),
                );
            }
        }
        i += 8;
    }
    // Horizontal maximum: halves, then quarters, then the last pair.
    let h = _mm_max_ps(
        _mm256_castps256_ps128(vmax),
        _mm256_extractf128_ps::<1>(vmax),
    );
    let h = _mm_max_ps(h, _mm_movehl_ps(h, h));
    _mm_cvtss_f32(_mm_max_ss(h, _mm_shuffle_ps::<1>(h, h)))
}

/// `n` rounded up to whole 8-lane vectors, plus one more vector (room for the shifted loads
/// of the cross terms).
fn padded(n: usize) -> usize {
    n.div_ceil(8) * 8 + 8
}

/// One orientation's blended table row and errors ([`BeliefFilter::accumulate`]), eight
/// distances at a time: e_s = o_s − Σ w_q · rows[q][s] for each sensor s (kept in `e`, each
/// sensor's run [`padded`]), err_sq[n] = |e(n)|² and err_cross[n] = e(n) · e(n + 1). Entries
/// at n ≥ tnd (err_cross: n ≥ tnd − 1) are finite filler. The same arithmetic as the scalar
/// loops there, up to rounding (fused multiply-adds).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_errors_avx2_fma(
    rows: [&[f32]; 4],
    w: [f32; 4],
    o: [f32; CONSTELLATION_SENSORS],
    tnd: usize,
    err_sq: &mut [f32],
    err_cross: &mut [f32],
    e: &mut [f32],
) {
    use std::arch::x86_64::*;
    let chunks = tnd.div_ceil(8);
    let run = padded(tnd);
    assert!(
        tnd >= 1
            && rows.iter().all(|r| r.len() >= CONSTELLATION_SENSORS * tnd)
            && err_sq.len() >= run - 8
            && err_cross.len() >= run - 8
            && e.len() >= CONSTELLATION_SENSORS * run
    );
    let lane_i = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let vw = [
        _mm256_set1_ps(w[0]),
        _mm256_set1_ps(w[1]),
        _mm256_set1_ps(w[2]),
        _mm256_set1_ps(w[3]),
    ];
    for (s, &os) in o.iter().enumerate() {
        let vo = _mm256_set1_ps(os);
        for c in 0..chunks {
            let at = s * tnd + 8 * c;
            let left = tnd - 8 * c;
            let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(left.min(8) as i32), lane_i);
            // SAFETY: the masked lanes are `at..at + left.min(8)`, within each row's
            // sensor-s run (asserted length); `e` holds CONSTELLATION_SENSORS runs of `run`.
            unsafe {
                let q0 = _mm256_maskload_ps(rows[0].as_ptr().add(at), mask);
                let q1 = _mm256_maskload_ps(rows[1].as_ptr().add(at), mask);
                let q2 = _mm256_maskload_ps(rows[2].as_ptr().add(at), mask);
                let q3 = _mm256_maskload_ps(rows[3].as_ptr().add(at), mask);
                let pred = _mm256_fmadd_ps(
                    vw[3],
                    q3,
                    _mm256_fmadd_ps(
                        vw[2],
                        q2,
                        _mm256_fmadd_ps(vw[1], q1, _mm256_mul_ps(vw[0], q0)),
                    ),
                );
                _mm256_storeu_ps(e.as_mut_ptr().add(s * run + 8 * c), _mm256_sub_ps(vo, pred));
            }
        }
    }
    for c in 0..chunks {
        let mut sq = _mm256_setzero_ps();
        let mut cross = _mm256_setzero_ps();
        for s in 0..CONSTELLATION_SENSORS {
            // SAFETY: s·run + 8c + 1 + 8 ≤ s·run + run (run ≥ 8·chunks + 8).
            unsafe {
                let p = e.as_ptr().add(s * run + 8 * c);
                let (e0, e1) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(1)));
                sq = _mm256_fmadd_ps(e0, e0, sq);
                cross = _mm256_fmadd_ps(e0, e1, cross);
            }
        }
        // SAFETY: 8c + 8 ≤ run − 8 ≤ both lengths (asserted).
        unsafe {
            _mm256_storeu_ps(err_sq.as_mut_ptr().add(8 * c), sq);
            _mm256_storeu_ps(err_cross.as_mut_ptr().add(8 * c), cross);
        }
    }
}

/// One finger's belief over s_0 on a uniform grid (module docs).
#[derive(Debug, Clone)]
pub struct BeliefFilter {
    grid: PoseGrid,
    params: BeliefParams,
    /// Surface normal of each orientation node (j, k), in the reference pad frame.
    normals: Vec<Vector3<f64>>,
    /// log b(s_0) per node, up to a constant, in grid order.
    log_belief: Vec<f32>,
    /// Largest value of `log_belief`.
    max_log: f32,
    /// Largest value of `log_belief` per orientation node (j, k) (its `d.count` states).
    orient_max: Vec<f32>,
    /// Most table distances the scratch below is sized for.
    table_d_capacity: usize,
    /// Scratch: one orientation's table row (sensor-major), blended over the angles (the
    /// AVX2 path keeps o − C there instead, each sensor's run [`padded`]).
    profile: Vec<f32>,
    /// Scratch: |o − C(d_n)|² at each table distance of the blended row.
    err_sq: Vec<f32>,
    /// Scratch: (o − C(d_n)) · (o − C(d_{n+1})) for neighbouring table distances.
    err_cross: Vec<f32>,
    /// Pad pose in the world at the first observation (a_0).
    reference: Option<Isometry3<f64>>,
    updates: u64,
}

impl BeliefFilter {
    /// A filter with a uniform prior over `grid`, to be updated with `table` (or any table
    /// with no more distances: the scratch profile is sized for it, `update` refuses larger).
    pub fn new(
        grid: PoseGrid,
        params: BeliefParams,
        table: &ForwardTable,
    ) -> Result<Self, BeliefError> {
        grid.validate().map_err(BeliefError::Config)?;
        if !(params.sigma.is_finite() && params.sigma > 0.0) {
            return Err(BeliefError::Config(format!(
                "sigma must be positive (got {})",
                params.sigma
            )));
        }
        if !(params.forgetting > 0.0 && params.forgetting <= 1.0) {
            return Err(BeliefError::Config(format!(
                "forgetting must be in (0, 1] (got {})",
                params.forgetting
            )));
        }
        let mut normals = Vec::with_capacity(grid.x_rot.count * grid.z_rot.count);
        for j in 0..grid.x_rot.count {
            for k in 0..grid.z_rot.count {
                normals.push(surface_normal(grid.x_rot.value(j), grid.z_rot.value(k)));
            }
        }
        Ok(Self {
            grid,
            params,
            normals,
            log_belief: vec![0.0; grid.len()],
            max_log: 0.0,
            orient_max: vec![0.0; grid.x_rot.count * grid.z_rot.count],
            table_d_capacity: table.grid().d.count,
            profile: vec![0.0; CONSTELLATION_SENSORS * padded(table.grid().d.count)],
            err_sq: vec![0.0; padded(table.grid().d.count)],
            err_cross: vec![0.0; padded(table.grid().d.count)],
            reference: None,
            updates: 0,
        })
    }

    /// The state grid.
    pub fn grid(&self) -> &PoseGrid {
        &self.grid
    }

    /// The parameters.
    pub fn params(&self) -> &BeliefParams {
        &self.params
    }

    /// Back to the uniform prior, forgetting the reference pose.
    pub fn reset(&mut self) {
        self.log_belief.fill(0.0);
        self.orient_max.fill(0.0);
        self.max_log = 0.0;
        self.reference = None;
        self.updates = 0;
    }

    /// The pad pose of the first observation, which s_0 is expressed in.
    pub fn reference(&self) -> Option<&Isometry3<f64>> {
        self.reference.as_ref()
    }

    /// Observations combined so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Combine one observation: `observation` is sensors 1–3 on the 1..100 scale
    /// (`Reflectivity::normalise` with the object's reflectivity), `pad_pose` the finger's
    /// pad frame in the world when it was taken (a_t). The first observation fixes the
    /// reference frame. Allocates nothing.
    pub fn update(
        &mut self,
        table: &ForwardTable,
        observation: &Readings,
        pad_pose: &Isometry3<f64>,
    ) -> Result<(), BeliefError> {
        if observation.iter().any(|o| !o.is_finite()) {
            return Err(BeliefError::BadInput(format!(
                "observation {observation:?} is not finite"
            )));
        }
        let pose_ok = pad_pose.translation.vector.iter().all(|v| v.is_finite())
            && pad_pose.rotation.coords.iter().all(|v| v.is_finite());
        if !pose_ok {
            return Err(BeliefError::BadInput("pad pose is not finite".into()));
        }
        let tg = *table.grid();
        if tg.d.count > self.table_d_capacity {
            return Err(BeliefError::Config(format!(
                "table has {} distances, the filter was made for {}",
                tg.d.count, self.table_d_capacity
            )));
        }
        let reference = *self.reference.get_or_insert(*pad_pose);
        // relative = T_t⁻¹ · T_0 maps reference-pad coordinates into the current pad frame.
        let rel = pad_pose.inverse() * reference;
        let r: Matrix3<f64> = *rel.rotation.to_rotation_matrix().matrix();
        let t = rel.translation.vector;

        self.max_log = self.accumulate_dispatch(table, observation, &r, &t);
        self.updates += 1;
        Ok(())
    }

    /// Run [`Self::accumulate`] compiled for AVX2 and FMA when the CPU has them (checked at
    /// run time; the workspace builds for baseline x86-64), else for the baseline.
    fn accumulate_dispatch(
        &mut self,
        table: &ForwardTable,
        observation: &Readings,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> f32 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above), the only
                // requirement of calling a function compiled with those features enabled.
                return unsafe { self.accumulate_avx2_fma(table, observation, r, t) };
            }
        }
        self.accumulate::<false>(table, observation, r, t)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn accumulate_avx2_fma(
        &mut self,
        table: &ForwardTable,
        observation: &Readings,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> f32 {
        self.accumulate::<true>(table, observation, r, t)
    }

    /// The measurement update of every state for the motion (r, t) = T_t⁻¹ · T_0; returns
    /// the new largest log-belief (and records each orientation's largest in `orient_max`).
    /// `AVX2`: the distances of each orientation go through [`distances_avx2_fma`] (only
    /// from [`Self::accumulate_avx2_fma`]).
    #[inline(always)]
    fn accumulate<const AVX2: bool>(
        &mut self,
        table: &ForwardTable,
        observation: &Readings,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> f32 {
        let tg = *table.grid();
        let inv_two_var = (0.5 / (self.params.sigma * self.params.sigma)) as f32;
        let o = observation.map(|v| v as f32);
        let floor = NORMALISED_FLOOR as f32;
        let unseen_ll = -inv_two_var * o.iter().map(|v| (v - floor) * (v - floor)).sum::<f32>();
        let gamma = self.params.forgetting as f32;
        let shift = self.max_log;

        let nd = self.grid.d.count;
        let (bel_d_min, bel_d_step) = (self.grid.d.min, self.grid.d.step());
        let tnd = tg.d.count;
        let t_inv_step = 1.0 / tg.d.step();
        let t_last = (tnd - 1) as f32;
        let (x_min, x_inv, x_cells) = (tg.x_rot.min, 1.0 / tg.x_rot.step(), tg.x_rot.count - 1);
        let (z_min, z_inv, z_cells) = (tg.z_rot.min, 1.0 / tg.z_rot.step(), tg.z_rot.count - 1);
        let profile = &mut self.profile[..];
        let err_sq = &mut self.err_sq[..];
        let err_cross = &mut self.err_cross[..];

        // Orientations in batches: first the motion mapping of every normal of the batch
        // (the rotation, both atan2 and the affine d_t = a·d_0 + b, branch-free: vectorised
        // across orientations), then each orientation's rows and distances.
        const BATCH: usize = 64;
        let n_orient = self.normals.len();
        let mut base = 0;
        while base < n_orient {
            let len = (n_orient - base).min(BATCH);
            let mut batch = [[0.0f64; BATCH]; 5];
            {
                let [my, ux, uz, aa, bb] = &mut batch;
                let (my, ux, uz) = (&mut my[..len], &mut ux[..len], &mut uz[..len]);
                let (aa, bb) = (&mut aa[..len], &mut bb[..len]);
                let normals = &self.normals[base..base + len];
                for q in 0..len {
                    let m0 = &normals[q];
                    let mt = r * m0;
                    my[q] = mt.y;
                    // The seen orientation in table units. Both atan2 have a positive x where
                    // it is used (m_t,y > MIN_VISIBLE_COS).
                    ux[q] = (atan2_right_half(mt.z, mt.y) - x_min) * x_inv;
                    uz[q] = (atan2_right_half(-mt.x, (mt.y * mt.y + mt.z * mt.z).sqrt()) - z_min)
                        * z_inv;
                    // d_t = a·d_0 + b along the current pad normal.
                    aa[q] = m0.y / mt.y;
                    bb[q] = mt.dot(t) / mt.y;
                }
            }
            let [my, ux, uz, aa, bb] = &batch;
            for q in 0..len {
                let jk = base + q;
                let slice = &mut self.log_belief[jk * nd..(jk + 1) * nd];
                let orient_max = &mut self.orient_max[jk];
                if my[q] <= MIN_VISIBLE_COS {
                    // The candidate plane is edge-on or behind the pad now: no return
                    // expected. v ↦ γ(v − shift) + c is monotone (rounding included), so the
                    // largest value maps to the new largest.
                    for l in slice.iter_mut() {
                        *l = gamma * (*l - shift) + unseen_ll;
                    }
                    *orient_max = gamma * (*orient_max - shift) + unseen_ll;
                    continue;
                }
                // Located in the table (clamped: constant extrapolation).
                let (j0, fx) = cell(ux[q], x_cells);
                let (k0, fz) = cell(uz[q], z_cells);
                let (a, b) = (aa[q], bb[q]);
                let w = [
                    (1.0 - fx) * (1.0 - fz),
                    (1.0 - fx) * fz,
                    fx * (1.0 - fz),
                    fx * fz,
                ];
                // Blend the four rows around it (flat runs of f32: vectorised).
                let (r0, r1, r2, r3) = (
                    table.row(j0, k0),
                    table.row(j0, k0 + 1),
                    table.row(j0 + 1, k0),
                    table.row(j0 + 1, k0 + 1),
                );
                #[cfg(target_arch = "x86_64")]
                let vector = AVX2;
                #[cfg(not(target_arch = "x86_64"))]
                let vector = false;
                if vector {
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: `AVX2` is true only in the instance called from
                    // `accumulate_avx2_fma`, which runs only when the CPU has AVX2 and FMA.
                    unsafe {
                        row_errors_avx2_fma([r0, r1, r2, r3], w, o, tnd, err_sq, err_cross, profile)
                    };
                } else {
                    for ((((p, a), b), c), d) in profile[..CONSTELLATION_SENSORS * tnd]
                        .iter_mut()
                        .zip(r0)
                        .zip(r1)
                        .zip(r2)
                        .zip(r3)
                    {
                        *p = w[0] * a + w[1] * b + w[2] * c + w[3] * d;
                    }
                    // The squared error at each table distance, and the cross terms between
                    // neighbours: with e(f) = (1 − f)·e_n + f·e_{n+1} along d, the interpolated
                    // squared error is (1 − f)²|e_n|² + 2f(1 − f) e_n·e_{n+1} + f²|e_{n+1}|² exactly,
                    // so the per-state work is three loads and a few multiplies.
                    let (c0, rest) = profile[..CONSTELLATION_SENSORS * tnd].split_at(tnd);
                    let (c1, c2) = rest.split_at(tnd);
                    for (n, q) in err_sq[..tnd].iter_mut().enumerate() {
                        let (e0, e1, e2) = (o[0] - c0[n], o[1] - c1[n], o[2] - c2[n]);
                        *q = e0 * e0 + e1 * e1 + e2 * e2;
                    }
                    for (n, q) in err_cross[..tnd - 1].iter_mut().enumerate() {
                        *q = (o[0] - c0[n]) * (o[0] - c0[n + 1])
                            + (o[1] - c1[n]) * (o[1] - c1[n + 1])
                            + (o[2] - c2[n]) * (o[2] - c2[n + 1]);
                    }
                }
                // In table units u_i = u_0 + i·du.
                let u0 = ((a * bel_d_min + b - tg.d.min) * t_inv_step) as f32;
                let du = (a * bel_d_step * t_inv_step) as f32;
                // One branch-free pass over the distances: u is clamped to the table, so states
                // that see the surface nearer than its first distance (or beyond its last) take
                // the end profile exactly (f = 0 at the first node, f = 1 at the last: constant
                // extrapolation), the rest interpolate.
                #[cfg(target_arch = "x86_64")]
                if AVX2 {
                    // SAFETY: `AVX2` is true only in the instance called from
                    // `accumulate_avx2_fma`, which runs only when the CPU has AVX2 and FMA.
                    *orient_max = unsafe {
                        distances_avx2_fma(
                            slice,
                            &err_sq[..tnd],
                            &err_cross[..tnd - 1],
                            [u0, du, t_last, gamma, shift, -inv_two_var],
                        )
                    };
                    continue;
                }
                for (i, l) in slice.iter_mut().enumerate() {
                    let u = (u0 + du * i as f32).max(0.0).min(t_last);
                    let i0 = (u as i32 as usize).min(tnd - 2);
                    let f = u - i0 as f32;
                    let g = 1.0 - f;
                    let ll =
                        g * g * err_sq[i0] + 2.0 * f * g * err_cross[i0] + f * f * err_sq[i0 + 1];
                    *l = gamma * (*l - shift) - inv_two_var * ll;
                }
                *orient_max = max_of(slice);
            }
            base += len;
        }
        max_of(&self.orient_max)
    }

    /// The belief's expectation, spread and mode (000 eq. 3), in the reference pad frame.
    ///
    /// States more than [`NEGLIGIBLE_LOG`] below the most probable one count as zero, and
    /// whole orientations whose largest value is that far down are skipped. The sums run
    /// lane-wise over the distances (one accumulator per distance, summed at the end), so
    /// the loop vectorises and needs no horizontal sum per orientation.
    pub fn estimate(&self) -> BeliefEstimate {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports AVX2 and FMA (checked just above).
                return unsafe { self.estimate_avx2_fma() };
            }
        }
        self.estimate_portable()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn estimate_avx2_fma(&self) -> BeliefEstimate {
        self.estimate_portable()
    }

    /// [`Self::estimate`], compiled for whatever features its caller has.
    #[inline(always)]
    fn estimate_portable(&self) -> BeliefEstimate {
        const LANES: usize = 32;
        let g = &self.grid;
        let (nd, nz) = (g.d.count, g.z_rot.count);
        let max = self.max_log;
        let cut = max - NEGLIGIBLE_LOG;
        let mut total = 0.0f64;
        let mut m1 = [0.0f64; 3];
        let mut m2 = [0.0f64; 3];
        for start in (0..nd).step_by(LANES) {
            let w = (nd - start).min(LANES);
            // Per distance: Σ p, Σ p·x, Σ p·x², Σ p·z, Σ p·z² over the orientations.
            let mut sums = [[0.0f64; LANES]; 5];
            for (jk, (row, &row_max)) in self
                .log_belief
                .chunks_exact(nd)
                .zip(&self.orient_max)
                .enumerate()
            {
                if row_max < cut {
                    continue;
                }
                let x = g.x_rot.value(jk / nz);
                let z = g.z_rot.value(jk % nz);
                let (xx, zz) = (x * x, z * z);
                let [s0, sx, sxx, sz, szz] = &mut sums;
                let (s0, sx, sxx) = (&mut s0[..w], &mut sx[..w], &mut sxx[..w]);
                let (sz, szz) = (&mut sz[..w], &mut szz[..w]);
                let mut ps = [0.0f32; LANES];
                let ps = &mut ps[..w];
                for (p, &l) in ps.iter_mut().zip(&row[start..start + w]) {
                    *p = weight(l, max);
                }
                for i in 0..w {
                    let p = ps[i] as f64;
                    s0[i] += p;
                    sx[i] += p * x;
                    sxx[i] += p * xx;
                    sz[i] += p * z;
                    szz[i] += p * zz;
                }
            }
            let [s0, sx, sxx, sz, szz] = &sums;
            for i in 0..w {
                let d = g.d.value(start + i);
                total += s0[i];
                m1[0] += s0[i] * d;
                m2[0] += s0[i] * d * d;
                m1[1] += sx[i];
                m2[1] += sxx[i];
                m1[2] += sz[i];
                m2[2] += szz[i];
            }
        }
        let mean = m1.map(|v| v / total);
        let var: [f64; 3] = std::array::from_fn(|c| (m2[c] / total - mean[c] * mean[c]).max(0.0));
        // The mode: the first state holding the largest value (the first strictly greater
        // one in grid order, as a scan would find).
        let best = self
            .orient_max
            .iter()
            .position(|&m| m == max)
            .and_then(|jk| {
                let row = &self.log_belief[jk * nd..(jk + 1) * nd];
                row.iter().position(|&l| l == max).map(|i| jk * nd + i)
            })
            .unwrap_or(0);
        BeliefEstimate {
            mean: SurfacePose::new(mean[0], mean[1], mean[2]),
            spread: SurfacePose::new(var[0].sqrt(), var[1].sqrt(), var[2].sqrt()),
            mode: g.pose_at(best),
            updates: self.updates,
        }
    }

    /// The probability of each grid state (normalised), in grid order; states more than
    /// [`NEGLIGIBLE_LOG`] below the most probable are zero, as in [`Self::estimate`].
    /// Allocates.
    pub fn probabilities(&self) -> Vec<f64> {
        let p: Vec<f64> = self
            .log_belief
            .iter()
            .map(|&l| {
                let t = l - self.max_log;
                if t >= -NEGLIGIBLE_LOG {
                    (t as f64).exp()
                } else {
                    0.0
                }
            })
            .collect();
        let total: f64 = p.iter().sum();
        p.into_iter().map(|v| v / total).collect()
    }

    /// The surface pose `pose` (in the reference frame) seen from the pad at `pad_pose` now;
    /// `None` before the first observation or when that plane is not in front of the pad.
    pub fn seen_now(&self, pose: &SurfacePose, pad_pose: &Isometry3<f64>) -> Option<SurfacePose> {
        let reference = self.reference?;
        pose.seen_from(&(pad_pose.inverse() * reference))
    }

    /// The plane of `pose` (in the reference frame) in the world: a point on it and its unit
    /// normal pointing towards where the finger was; `None` before the first observation.
    pub fn plane_in_world(&self, pose: &SurfacePose) -> Option<(Point3<f64>, Vector3<f64>)> {
        let reference = self.reference?;
        Some((
            reference * pose.point(),
            reference.rotation * -pose.normal(),
        ))
    }

    /// Memory the filter holds (bytes): belief, per-orientation maxima, normals, scratch,
    /// and the struct.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + std::mem::size_of_val(self.log_belief.as_slice())
            + std::mem::size_of_val(self.orient_max.as_slice())
            + std::mem::size_of_val(self.normals.as_slice())
            + std::mem::size_of_val(self.profile.as_slice())
            + std::mem::size_of_val(self.err_sq.as_slice())
            + std::mem::size_of_val(self.err_cross.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pretouch::calibration::CalibrationSet;
    use crate::pretouch::lwlr::ForwardModel;
    use crate::pretouch::pose_grid::Axis;
    use nalgebra::{Translation3, UnitQuaternion};

    /// A synthetic constellation: three sensors at the triangle's corners on a 12 mm base,
    /// 4 mm behind the pad, each reading ∝ cos(incidence) / (ray length + 5 mm)².
    fn synthetic_readings(s: &SurfacePose) -> Readings {
        let sensors = [
            Point3::new(-0.006, -0.004, -0.004),
            Point3::new(0.006, -0.004, -0.004),
            Point3::new(0.0, -0.004, 0.008),
        ];
        let m = s.normal();
        sensors.map(|p| {
            // Ray p + λŷ meets the plane m·x = d·m_y where λ = (d m_y − m·p) / m_y.
            let lambda = (s.d * m.y - m.dot(&p.coords)) / m.y;
            if lambda <= 0.0 || m.y <= 0.0 {
                return 0.0;
            }
            900.0 * m.y * (0.009f64 * 0.009) / (lambda + 0.005).powi(2)
        })
    }

    fn synthetic_model() -> (ForwardModel, ForwardTable) {
        let a = 80f64.to_radians();
        let grid = PoseGrid::new(
            Axis::new(0.0, 0.04, 21).unwrap(),
            Axis::new(-a, a, 17).unwrap(),
            Axis::new(-a, a, 17).unwrap(),
        )
        .unwrap();
        let set = CalibrationSet::record("synthetic", grid, synthetic_readings).unwrap();
        let model = ForwardModel::new(&set);
        let table = model.tabulate(model.table_grid_for(&PoseGrid::default_belief()));
        (model, table)
    }

    /// The finger's pad pose at step `n` of a closing motion: it advances towards the surface
    /// along its normal while pitching about x (curling) and rolling a little (spread).
    fn pad_pose_at(n: usize) -> Isometry3<f64> {
        let f = n as f64 / 30.0;
        let rot = UnitQuaternion::from_euler_angles(
            (-25.0 + 50.0 * f).to_radians(),
            0.0,
            (10.0 * (6.0 * f).sin()).to_radians(),
        );
        Isometry3::from_parts(Translation3::new(0.0, 0.02 * f, 0.004 * f), rot)
    }

    #[test]
    fn the_belief_converges_on_a_tilted_plane() {
        let (model, table) = synthetic_model();
        let mut filter =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        // The true surface, expressed in the pad frame of the first observation.
        let truth = SurfacePose::new(0.024, 20f64.to_radians(), -12f64.to_radians());
        let start = pad_pose_at(0);
        let prior = filter.estimate();
        let reflectivity = model.reference();
        for n in 0..30 {
            let pose = pad_pose_at(n);
            let seen = truth.seen_from(&(pose.inverse() * start)).unwrap();
            let raw = synthetic_readings(&seen);
            filter
                .update(&table, &reflectivity.normalise(&raw), &pose)
                .unwrap();
        }
        let e = filter.estimate();
        assert_eq!(e.updates, 30);
        assert!((e.mean.d - truth.d).abs() < 0.003, "d {:?}", e.mean);
        assert!(
            (e.mean.x_rot - truth.x_rot).abs().to_degrees() < 6.0,
            "x_rot {}",
            e.mean.x_rot.to_degrees()
        );
        assert!(
            (e.mean.z_rot - truth.z_rot).abs().to_degrees() < 12.0,
            "z_rot {}",
            e.mean.z_rot.to_degrees()
        );
        // The spread shrank from the uniform prior's on every axis.
        assert!(e.spread.d < 0.5 * prior.spread.d);
        assert!(e.spread.x_rot < 0.5 * prior.spread.x_rot);
        assert!(e.spread.z_rot < prior.spread.z_rot);
    }

    /// The straightforward filter, state by state in f64: the motion update by
    /// `SurfacePose::seen_from`, the prediction by trilinear `ForwardTable::lookup`.
    fn reference_log_likelihood(
        table: &ForwardTable,
        grid: &PoseGrid,
        o: &Readings,
        rel: &Isometry3<f64>,
    ) -> Vec<f64> {
        let k = 0.5 / (OBSERVATION_SIGMA * OBSERVATION_SIGMA);
        (0..grid.len())
            .map(|n| {
                let c = match grid.pose_at(n).seen_from(rel) {
                    Some(seen) => table.lookup(&seen),
                    None => [NORMALISED_FLOOR; 3],
                };
                -k * (0..3).map(|s| (o[s] - c[s]).powi(2)).sum::<f64>()
            })
            .collect()
    }

    fn check_against_reference(filter: &mut BeliefFilter, table: &ForwardTable) {
        let grid = *filter.grid();
        let start = pad_pose_at(0);
        let mut reference = vec![0.0f64; grid.len()];
        let observations = [[42.0, 37.0, 55.0], [60.0, 20.0, 35.0], [15.0, 18.0, 12.0]];
        for (n, o) in observations.iter().enumerate() {
            let pose = pad_pose_at(7 * n);
            filter.update(table, o, &pose).unwrap();
            let ll = reference_log_likelihood(table, &grid, o, &(pose.inverse() * start));
            for (r, l) in reference.iter_mut().zip(ll) {
                *r += l;
            }
        }
        let max = reference.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let fmax = filter.max_log as f64;
        let mut checked = 0;
        for (n, (&r, &l)) in reference.iter().zip(&filter.log_belief).enumerate() {
            // Relative to the most probable state; fast_atan2's 1.2e-5 rad and f32 rounding
            // move a log-likelihood of tens of nats by well under 0.01.
            let (want, got) = (r - max, l as f64 - fmax);
            if want > -40.0 {
                checked += 1;
                assert!(
                    (want - got).abs() < 0.01 + 1e-4 * want.abs(),
                    "state {n}: {got} vs {want}"
                );
            }
        }
        assert!(checked > 1000, "{checked} states compared");
        // The estimate against the f64 sum over every state.
        let p: Vec<f64> = reference.iter().map(|r| (r - max).exp()).collect();
        let total: f64 = p.iter().sum();
        let e = filter.estimate();
        let mean_d: f64 = p
            .iter()
            .enumerate()
            .map(|(n, p)| p * grid.pose_at(n).d)
            .sum::<f64>()
            / total;
        let mean_x: f64 = p
            .iter()
            .enumerate()
            .map(|(n, p)| p * grid.pose_at(n).x_rot)
            .sum::<f64>()
            / total;
        assert!((e.mean.d - mean_d).abs() < 1e-5, "{} vs {mean_d}", e.mean.d);
        assert!(
            (e.mean.x_rot - mean_x).abs() < 1e-3,
            "{} vs {mean_x}",
            e.mean.x_rot
        );
        let best = (0..grid.len())
            .max_by(|&a, &b| reference[a].total_cmp(&reference[b]))
            .unwrap();
        let mode = grid.pose_at(best);
        // The mode may be a near-tie neighbour; it must be as probable up to the tolerance.
        let mode_n = (0..grid.len())
            .find(|&n| grid.pose_at(n) == e.mode)
            .unwrap();
        assert!(
            reference[mode_n] > reference[best] - 0.02,
            "{:?} vs {mode:?}",
            e.mode
        );
    }

    #[test]
    fn the_update_matches_the_state_by_state_filter() {
        let (_, table) = synthetic_model();
        let mut f =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        check_against_reference(&mut f, &table);
    }

    #[test]
    fn the_portable_update_matches_the_vector_one() {
        let (_, table) = synthetic_model();
        let mut vector =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        let mut portable = vector.clone();
        for n in 0..10 {
            let pose = pad_pose_at(3 * n);
            let o = [30.0 + n as f64, 40.0, 50.0 - n as f64];
            vector.update(&table, &o, &pose).unwrap();
            // The baseline instance, whatever the CPU.
            let reference = *portable.reference.get_or_insert(pose);
            let rel = pose.inverse() * reference;
            let r = *rel.rotation.to_rotation_matrix().matrix();
            portable.max_log =
                portable.accumulate::<false>(&table, &o, &r, &rel.translation.vector);
            portable.updates += 1;
        }
        for (a, b) in vector.log_belief.iter().zip(&portable.log_belief) {
            assert!((a - b).abs() <= 1e-4 * a.abs().max(1.0), "{a} vs {b}");
        }
        assert_eq!(vector.orient_max.len(), portable.orient_max.len());
        let (ev, ep) = (vector.estimate(), portable.estimate());
        assert!((ev.mean.d - ep.mean.d).abs() < 1e-6);
    }

    #[test]
    fn the_helpers_are_exact_where_it_matters() {
        use crate::pretouch::surface_pose::fast_atan2;
        for i in 0..400 {
            let a = -1.55 + 3.1 * i as f64 / 399.0;
            for r in [1e-3, 0.7, 1.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                assert_eq!(atan2_right_half(y, x).to_bits(), fast_atan2(y, x).to_bits());
            }
        }
        assert_eq!(exp_small(0.0), 1.0);
        let mut worst: f64 = 0.0;
        for i in 0..=31_000 {
            let t = -(i as f32) * 0.001;
            let want = (t as f64).exp();
            worst = worst.max((exp_small(t) as f64 - want).abs() / want);
        }
        assert!(worst < 3e-7, "exp_small relative error {worst}");
        assert_eq!(weight(-30.5, 0.0), 0.0);
        assert_eq!(
            max_of(&[1.0, 5.0, -2.0, 3.0, 0.0, 4.9, 5.0, 1.0, 7.0, -1.0]),
            7.0
        );
        assert_eq!(max_of(&[]), f32::NEG_INFINITY);
    }

    #[test]
    fn a_uniform_prior_has_the_grid_centre_as_expectation() {
        let (_, table) = synthetic_model();
        let g = PoseGrid::default_belief();
        let f = BeliefFilter::new(g, BeliefParams::default(), &table).unwrap();
        let e = f.estimate();
        assert!((e.mean.d - 0.019).abs() < 1e-9);
        assert!(e.mean.x_rot.abs() < 1e-9 && e.mean.z_rot.abs() < 1e-9);
        // Uniform over 20 values 2 mm apart: sd = 2 mm · √((20² − 1)/12).
        let sd = 0.002 * ((400.0f64 - 1.0) / 12.0).sqrt();
        assert!((e.spread.d - sd).abs() < 1e-9, "{} vs {sd}", e.spread.d);
        assert_eq!(f.reference(), None);
    }

    #[test]
    fn one_update_without_motion_is_the_gaussian_likelihood_of_the_table() {
        // With no motion s_t = s_0, and a table on the belief grid itself the prediction is
        // the table value at each node exactly, so after one update
        // b(s) ∝ exp(−|o − C(s)|² / 2σ²) node by node.
        let (model, _) = synthetic_model();
        let g = PoseGrid::new(
            Axis::new(0.0, 0.04, 11).unwrap(),
            Axis::new(-0.6, 0.6, 7).unwrap(),
            Axis::new(-0.6, 0.6, 5).unwrap(),
        )
        .unwrap();
        let table = model.tabulate(g);
        let mut f = BeliefFilter::new(g, BeliefParams::default(), &table).unwrap();
        let o = [60.0, 40.0, 20.0];
        f.update(&table, &o, &Isometry3::identity()).unwrap();
        let p = f.probabilities();
        let lik: Vec<f64> = (0..g.len())
            .map(|n| table.value(n))
            .map(|c| {
                let e2: f64 = (0..3).map(|s| (o[s] - c[s] as f64).powi(2)).sum();
                (-e2 / (2.0 * OBSERVATION_SIGMA * OBSERVATION_SIGMA)).exp()
            })
            .collect();
        let total: f64 = lik.iter().sum();
        for (n, (a, b)) in p.iter().zip(&lik).enumerate() {
            assert!(
                (a - b / total).abs() < 1e-4 * (b / total) + 1e-9,
                "node {n}: {a} vs {}",
                b / total
            );
        }
    }

    #[test]
    fn forgetting_lets_the_estimate_follow_a_changed_surface() {
        // The finger holds still over surface A (12 mm) for 30 readings, then the surface
        // under it changes to B (6 mm) for 10 more. Plain Bayes weighs all 40 equally and
        // stays between; with γ = 0.7 A's evidence has decayed by 0.7¹⁰ ≈ 0.03, so the
        // forgetful estimate is nearer B.
        let (model, table) = synthetic_model();
        let r = model.reference();
        let a = SurfacePose::new(0.012, 0.0, 0.0);
        let b = SurfacePose::new(0.006, 0.0, 0.0);
        let run = |gamma: f64| {
            let params = BeliefParams {
                forgetting: gamma,
                ..Default::default()
            };
            let mut f = BeliefFilter::new(PoseGrid::default_belief(), params, &table).unwrap();
            for n in 0..40 {
                let s = if n < 30 { a } else { b };
                f.update(
                    &table,
                    &r.normalise(&synthetic_readings(&s)),
                    &Isometry3::identity(),
                )
                .unwrap();
            }
            f.estimate().mean.d
        };
        let plain = run(1.0);
        let forgetful = run(0.7);
        assert!(
            (forgetful - b.d).abs() < (plain - b.d).abs(),
            "forgetful {forgetful}, plain {plain}"
        );
    }

    #[test]
    fn bad_inputs_leave_the_belief_unchanged() {
        let (_, table) = synthetic_model();
        let mut f =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        f.update(&table, &[50.0, 40.0, 30.0], &Isometry3::identity())
            .unwrap();
        let before = f.probabilities();
        assert!(matches!(
            f.update(&table, &[f64::NAN, 1.0, 1.0], &Isometry3::identity()),
            Err(BeliefError::BadInput(_))
        ));
        let nan_pose = Isometry3::translation(f64::INFINITY, 0.0, 0.0);
        assert!(f.update(&table, &[1.0; 3], &nan_pose).is_err());
        assert_eq!(f.probabilities(), before);
        assert_eq!(f.updates(), 1);
        let bad = BeliefParams {
            sigma: 0.0,
            forgetting: 1.0,
        };
        assert!(BeliefFilter::new(PoseGrid::default_belief(), bad, &table).is_err());
        let bad = BeliefParams {
            sigma: 25.0,
            forgetting: 1.5,
        };
        assert!(BeliefFilter::new(PoseGrid::default_belief(), bad, &table).is_err());
    }

    #[test]
    fn long_runs_stay_bounded_and_reset_restores_the_prior() {
        let (_, table) = synthetic_model();
        let mut f =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        for _ in 0..2000 {
            f.update(&table, &[100.0, 1.0, 100.0], &Isometry3::identity())
                .unwrap();
        }
        assert!(
            f.max_log.is_finite() && f.max_log.abs() < 100.0,
            "{}",
            f.max_log
        );
        let e = f.estimate();
        assert!(e.mean.d.is_finite() && e.spread.d.is_finite());
        f.reset();
        let p = f.probabilities();
        assert!(p.iter().all(|v| (v - p[0]).abs() < 1e-15));
        assert_eq!(f.updates(), 0);
    }

    #[test]
    fn estimates_map_into_the_current_frame_and_the_world() {
        let (_, table) = synthetic_model();
        let mut f =
            BeliefFilter::new(PoseGrid::default_belief(), BeliefParams::default(), &table).unwrap();
        let s = SurfacePose::new(0.02, 0.0, 0.0);
        assert!(f.seen_now(&s, &Isometry3::identity()).is_none());
        let a0 = Isometry3::translation(1.0, 2.0, 3.0);
        f.update(&table, &[50.0; 3], &a0).unwrap();
        // 5 mm further along the pad normal (world y here), the plane is 5 mm nearer.
        let now = f
            .seen_now(&s, &Isometry3::translation(1.0, 2.005, 3.0))
            .unwrap();
        assert!((now.d - 0.015).abs() < 1e-12);
        let (p, n) = f.plane_in_world(&s).unwrap();
        assert!((p - Point3::new(1.0, 2.02, 3.0)).norm() < 1e-12);
        assert!((n + Vector3::y()).norm() < 1e-12);
        assert!(f.memory_bytes() > 20 * 31 * 31 * 4);
    }
}
