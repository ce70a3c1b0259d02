//! Damped-least-squares inverse kinematics with joint limits (crates.md §6 pick: our own DLS
//! on nalgebra). Step: `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`, with `e` = (position error, orientation
//! error as a rotation vector), clamped per step and projected onto the joint ranges.
//! Deterministic: a fixed iteration order, no randomness; the caller gives the start.

use nalgebra::{DMatrix, DVector, Isometry3};

use super::{DhChain, JointLimit, KinematicsError};

/// Tuning of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Damping λ (larger: more robust near singularities, slower).
    pub damping: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Position tolerance [m].
    pub position_tolerance: f64,
    /// Orientation tolerance [rad].
    pub orientation_tolerance: f64,
    /// Weight of the orientation rows (0 = position only).
    pub orientation_weight: f64,
    /// Largest joint change per iteration [rad].
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            damping: 0.05,
            max_iterations: 300,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            orientation_weight: 1.0,
            max_step: 0.2,
        }
    }
}

/// A converged solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, inside the limits.
    pub q: Vec<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Final position error [m].
    pub position_error: f64,
    /// Final orientation error [rad].
    pub orientation_error: f64,
}

/// Pose error of `current` towards `target`: (translation, rotation vector), parent frame.
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> ([f64; 3], [f64; 3]) {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    ([dp.x, dp.y, dp.z], [dr.x, dr.y, dr.z])
}

/// Solve for the tool pose `target` starting from `q0`; on failure the error reports how
/// close it came (see [`solve_ik_best`] for the joint values themselves).
pub fn solve_ik(
    chain: &DhChain,
    limits: &[JointLimit],
    target: &Isometry3<f64>,
    q0: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, KinematicsError> {
    let sol = solve_ik_best(chain, limits, target, q0, options)?;
    let w = options.orientation_weight;
    if sol.position_error <= options.position_tolerance
        && (w == 0.0 || sol.orientation_error <= options.orientation_tolerance)
    {
        Ok(sol)
    } else {
        Err(KinematicsError::IkNotConverged {
            position_error: sol.position_error,
            orientation_error: sol.orientation_error,
            iterations: sol.iterations,
        })
    }
}

/// Like [`solve_ik`], but returns the last iterate even when it missed the tolerance
/// (errors only for malformed input).
pub fn solve_ik_best(
    chain: &DhChain,
    limits: &[JointLimit],
    target: &Isometry3<f64>,
    q0: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, KinematicsError> {
    let n = chain.dof();
    if limits.len() != n {
        return Err(KinematicsError::WrongJointCount {
            expected: n,
            got: limits.len(),
        });
    }
    if !(target.translation.vector.iter().all(|v| v.is_finite())
        && target.rotation.coords.iter().all(|v| v.is_finite()))
    {
        return Err(KinematicsError::NonFinite);
    }
    let mut q: Vec<f64> = q0.to_vec();
    chain.check_len(&q)?;
    for (qi, l) in q.iter_mut().zip(limits) {
        *qi = l.clamp(*qi);
    }
    let w = options.orientation_weight;
    let rows = if w > 0.0 { 6 } else { 3 };
    for it in 0..=options.max_iterations {
        let current = chain.forward(&q)?;
        let (dp, dr) = pose_error(&current, target);
        let pos_err = (dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]).sqrt();
        let ori_err = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
        let converged = pos_err <= options.position_tolerance
            && (w == 0.0 || ori_err <= options.orientation_tolerance);
        if converged {
            return Ok(IkSolution {
                q,
                iterations: it,
                position_error: pos_err,
                orientation_error: ori_err,
            });
        }
        if it == options.max_iterations {
            break;
        }
        let jfull = chain.jacobian(&q)?;
        let mut j = DMatrix::zeros(rows, n);
        let mut e = DVector::zeros(rows);
        for r in 0..3 {
            e[r] = dp[r];
            for c in 0..n {
                j[(r, c)] = jfull[(r, c)];
            }
        }
        if rows == 6 {
            for r in 0..3 {
                e[r + 3] = w * dr[r];
                for c in 0..n {
                    j[(r + 3, c)] = w * jfull[(r + 3, c)];
                }
            }
        }
        // Damping fades as the error shrinks, so the last iterations converge like
        // Gauss–Newton while far-away starts stay robust near singularities.
        let err_norm = e.norm();
        let lambda = options.damping * err_norm / (err_norm + 0.01);
        // Joints pinned at a limit and pushed outwards are taken out of the Jacobian and the
        // step is solved again, so redundant arms use their other joints instead of stalling.
        let mut dq = DVector::zeros(n);
        for _pass in 0..3 {
            let jjt = &j * j.transpose() + DMatrix::identity(rows, rows) * (lambda * lambda);
            let Some(chol) = jjt.cholesky() else {
                break;
            };
            dq = j.transpose() * chol.solve(&e);
            let mut pinned = false;
            for c in 0..n {
                let blocked = (q[c] <= limits[c].lower && dq[c] < 0.0)
                    || (q[c] >= limits[c].upper && dq[c] > 0.0);
                if blocked && j.column(c).iter().any(|v| *v != 0.0) {
                    j.column_mut(c).fill(0.0);
                    pinned = true;
                }
            }
            if !pinned {
                break;
            }
        }
        let largest = dq.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let scale = if largest > options.max_step {
            options.max_step / largest
        } else {
            1.0
        };
        for ((qi, d), l) in q.iter_mut().zip(dq.iter()).zip(limits) {
            *qi = l.clamp(*qi + d * scale);
        }
    }
    let current = chain.forward(&q)?;
    let (dp, dr) = pose_error(&current, target);
    let pos_err = (dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]).sqrt();
    let ori_err = (dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]).sqrt();
    Ok(IkSolution {
        q,
        iterations: options.max_iterations,
        position_error: pos_err,
        orientation_error: ori_err,
    })
}

/// Largest gradient gain of [`centring_step`]: with the cost's gradient `2 (q − mid) / half²`,
/// one step closes at most `0.1 / half²` of a joint's distance to its middle.
const CENTRING_GAIN: f64 = 0.05;

/// One step of joint-range centring in the tool's null space, for redundant arms (the 7-DOF
/// WAM and Baxter): `Δq = (I − J⁺J) · (−rate · ∇c)` with the cost
/// `c = Σ ((q_i − mid_i) / half_range_i)²`, so the spare degree of freedom drifts the joints
/// away from their limits while the tool pose stays (to first order) where it is. Without it,
/// a long straight line tracked by plain DLS can end with a joint pinned at its limit, from
/// where a short further move has no solution (the shake after a WAM grasp did). `rate` is the
/// largest joint change [rad] the step may make; the result is clamped into the ranges. A
/// chain with no more joints than task rows gets no change.
pub fn centring_step(
    chain: &DhChain,
    limits: &[JointLimit],
    q: &[f64],
    rate: f64,
) -> Result<Vec<f64>, KinematicsError> {
    let n = chain.dof();
    if limits.len() != n {
        return Err(KinematicsError::WrongJointCount {
            expected: n,
            got: limits.len(),
        });
    }
    chain.check_len(q)?;
    if n <= 6 || rate <= 0.0 {
        return Ok(q.to_vec());
    }
    let j = chain.jacobian(q)?;
    let grad = DVector::from_iterator(
        n,
        q.iter().zip(limits).map(|(qi, l)| {
            let half = 0.5 * (l.upper - l.lower);
            let mid = 0.5 * (l.upper + l.lower);
            2.0 * (qi - mid) / (half * half)
        }),
    );
    // Undamped pseudo-inverse when J J^T is well conditioned; a little damping otherwise, so
    // the projection stays bounded near a singularity.
    let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * 1e-6;
    let Some(chol) = jjt.cholesky() else {
        return Ok(q.to_vec());
    };
    let projected = &grad - j.transpose() * chol.solve(&(&j * &grad));
    let largest = projected.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if largest < 1e-12 {
        return Ok(q.to_vec());
    }
    // Capped at `rate`; near the middle the gradient's own size takes over, so the joints
    // settle instead of oscillating about it.
    let gain = (rate / largest).min(CENTRING_GAIN);
    Ok(q.iter()
        .zip(projected.iter())
        .zip(limits)
        .map(|((qi, d), l)| l.clamp(qi - d * gain))
        .collect())
}
