//! Grasp stability as a wrench problem: can the hand's contacts, each within its own
//! friction cone and its finger's force limit, balance the load on the object?
//!
//! **The load.** For the object to follow the palm, the hand must apply the force
//! `F_req = m (a_palm − g) − F_agents` through the centre of mass c (a: the palm's linear
//! acceleration, g: gravity, F_agents: a receiver's pull), and so the moment
//! `(c − q) × F_req` about a reference point q (the force-weighted centroid of the pressing
//! contacts). Angular acceleration of the palm is neglected: that, and solving the contact
//! forces without contact dynamics (no stick–slip transients, no finger compliance), is the
//! quasi-static assumption, and the only one.
//!
//! **The contacts.** A finger contact i at p_i with inward normal n_i presses with the squeeze
//! N_i its drive applies. The load may change its normal force by `u_i − d_i`: `u_i ∈ [0,
//! R_i]` more, up to the finger's drive limit (R_i = F_max − N_i), or `d_i ∈ [0, N_i]` less
//! (it unloads). Its friction stays in the cone of what it still presses with,
//! `‖f_t,i‖ ≤ μ (N_i − d_i)` (a second-order cone), and, being a soft finger with a Hertzian
//! patch of radius a_i, it resists a torsion about n_i of `|τ_i| ≤ (3π/16) μ a_i (N_i − d_i)`.
//! A palm contact only pushes (any force along its normal, no friction). *Design decision:*
//! friction is bounded by the commanded squeeze, not by the drive's force limit: extra normal
//! force the load pushes into a finger (u_i) carries the load along the normal but buys no
//! friction. Bounding by the limit would let an optimiser squeeze harder than the fingers
//! do — a 5 N pinch would hold like a 15 N one and the commanded effort would not matter.
//! This is conservative where a load presses an object into a finger at a slant.
//!
//! **The verdict.** With w = the wrench the contacts supply, the solver minimises Gauss's
//! constraint, `½ (ΔF ᵀ ΔF / m + ΔT ᵀ ΔT / I_q)` for the residual `(ΔF, ΔT) = W_req − w`
//! (I_q: the object's moment of inertia about q, `m (k² + |c − q|²)` for a radius of gyration
//! k). A zero residual means the grasp holds. Otherwise the object slips relative to the
//! hand: the problem is solved again at kinetic friction (μ_k = 0.8 μ), and the residual gives
//! the relative accelerations, `a = −ΔF / m` and `α = −ΔT / I_q` about q — a slide, a turn in
//! the hand, or both, whichever the contact geometry leaves unresisted.
//!
//! **The solver** is [clarabel](https://docs.rs/clarabel), an interior-point conic solver in
//! pure Rust (zero, non-negative and second-order cones with a quadratic objective). Before
//! calling it, the last solution that held is tried again: corrected to the new load by the
//! least-norm change of contact forces, it is checked against every constraint, and if it
//! passes, it is a proof that the grasp still holds (the same verdict the solver would give,
//! since holding is a feasibility question). Only a grasp whose certificate fails is solved.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    SupportedConeT::{NonnegativeConeT, SecondOrderConeT, ZeroConeT},
};
use nalgebra::{Matrix6, Point3, Vector3, Vector6};

use crate::hands::{LinkContact, PALM};

/// Kinetic / static friction ratio.
pub const KINETIC_RATIO: f64 = 0.8;
/// Torsional friction of a Hertzian patch of radius a under force N: `(3π/16) μ a N`.
pub const TORSION_FACTOR: f64 = 3.0 * std::f64::consts::PI / 16.0;
/// A squeeze below this is no squeeze [N].
const PRESSING: f64 = 1e-9;

/// One contact as the grasp model sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspContact {
    /// Contact point, world.
    pub point: Point3<f64>,
    /// Unit normal from hand into object.
    pub normal: Vector3<f64>,
    /// Normal force the drive presses with [N] (palm: 0).
    pub squeeze: f64,
    /// How much more the contact can push along its normal [N] (palm: unbounded).
    pub reserve: f64,
    /// Contact patch radius [m] (torsional friction).
    pub patch_radius: f64,
}

impl GraspContact {
    /// From a hand contact, the finger's drive limit and the patch radius.
    pub fn from_link(c: &LinkContact, max_force: f64, patch_radius: f64) -> Self {
        let palm = c.finger == PALM;
        Self {
            point: c.point,
            normal: c.normal,
            squeeze: if palm { 0.0 } else { c.force.max(0.0) },
            reserve: if palm {
                f64::INFINITY
            } else {
                (max_force - c.force).max(0.0)
            },
            patch_radius,
        }
    }

    fn grips(&self) -> bool {
        self.squeeze > PRESSING
    }
}

/// What the hand must hold: the force it must apply through the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// `m (a_palm − g) − F_agents` [N], world.
    pub force: Vector3<f64>,
    /// Centre of mass, world.
    pub com: Point3<f64>,
    /// Mass [kg].
    pub mass: f64,
    /// Radius of gyration about the centre of mass [m].
    pub gyration: f64,
}

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspEvaluation {
    /// The load is balanced within the cones and the force limits.
    pub holds: bool,
    /// The contacts carry the force, if not the torque: the object follows the hand, turning
    /// in it (true whenever `holds`).
    pub carries: bool,
    /// Whether any finger presses at all (otherwise there is no grasp).
    pub pressed: bool,
    /// Force the hand actually applies to the object [N].
    pub applied: Vector3<f64>,
    /// Linear acceleration of the object relative to the hand when slipping [m/s²].
    pub slip_acceleration: Vector3<f64>,
    /// Angular acceleration of the object relative to the hand about `pivot` [rad/s²].
    pub spin_acceleration: Vector3<f64>,
    /// The point the object turns about: the pressing contacts' force-weighted centroid.
    pub pivot: Point3<f64>,
    /// The solver gave no usable answer (the verdict then is "slips", without acceleration).
    pub solver_failed: bool,
    /// Conic programs solved for this verdict: 0 when the last solution still certified the
    /// grasp, 1 when it held, 2 when it slipped (static, then kinetic).
    pub solves: u32,
}

/// Contact forces that balanced the load, kept to certify the next step cheaply.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Certificate {
    /// Per contact, whether it grips (the variables' layout).
    layout: Vec<bool>,
    /// The problem's variables, without the residual.
    x: Vec<f64>,
}

/// Evaluate `contacts` against `load` with friction coefficient `mu`. `certificate` holds the
/// last solution that held (updated here).
pub fn evaluate(
    contacts: &[GraspContact],
    mu: f64,
    load: &Load,
    certificate: &mut Option<Certificate>,
) -> GraspEvaluation {
    let total: f64 = contacts
        .iter()
        .filter(|c| c.grips())
        .map(|c| c.squeeze)
        .sum();
    let pressed = total > PRESSING;
    let pivot = if pressed {
        Point3::from(
            contacts
                .iter()
                .filter(|c| c.grips())
                .map(|c| c.point.coords * c.squeeze)
                .sum::<Vector3<f64>>()
                / total,
        )
    } else {
        load.com
    };
    let mut verdict = GraspEvaluation {
        holds: false,
        carries: false,
        pressed,
        applied: Vector3::zeros(),
        slip_acceleration: Vector3::zeros(),
        spin_acceleration: Vector3::zeros(),
        pivot,
        solver_failed: false,
        solves: 0,
    };
    if !pressed {
        *certificate = None;
        return verdict;
    }
    let problem = Problem::new(contacts, mu, load, pivot);
    if let Some(cert) = certificate.as_mut()
        && let Some(x) = problem.certified(contacts, cert)
    {
        cert.x = x;
        verdict.holds = true;
        verdict.carries = true;
        verdict.applied = load.force;
        return verdict;
    }
    verdict.solves = 1;
    let Some((residual, x)) = problem.solve() else {
        *certificate = None;
        verdict.solver_failed = true;
        return verdict;
    };
    if problem.balanced(&residual) {
        *certificate = Some(Certificate {
            layout: contacts.iter().map(GraspContact::grips).collect(),
            x,
        });
        verdict.holds = true;
        verdict.carries = true;
        verdict.applied = load.force;
        return verdict;
    }
    *certificate = None;
    let kinetic = Problem::new(contacts, KINETIC_RATIO * mu, load, pivot);
    verdict.solves = 2;
    let Some((residual, _)) = kinetic.solve() else {
        verdict.solver_failed = true;
        return verdict;
    };
    let force = residual.fixed_rows::<3>(0).into_owned();
    let torque = residual.fixed_rows::<3>(3).into_owned();
    verdict.carries = kinetic.balanced(&Vector6::new(force.x, force.y, force.z, 0.0, 0.0, 0.0));
    verdict.applied = load.force - force;
    verdict.slip_acceleration = -force / load.mass.max(1e-9);
    verdict.spin_acceleration = -torque / kinetic.inertia;
    verdict
}

/// The conic program for one contact set and load (see the module docs).
///
/// Variables: per gripping contact `[u, d, f1, f2, τ]`, per push-only contact `[u]`, then the
/// residual `(ΔF, ΔT)`.
struct Problem {
    /// Columns of the 6-row wrench map for the contact variables, in variable order.
    wrench_columns: Vec<Vector6<f64>>,
    /// The wrench the contacts must add to the squeeze's.
    target: Vector6<f64>,
    /// Per contact: its first variable and its bounds.
    bounds: Vec<ContactBounds>,
    inertia: f64,
    mass: f64,
    force_scale: f64,
}

#[derive(Debug, Clone, Copy)]
struct ContactBounds {
    first: usize,
    squeeze: f64,
    reserve: f64,
    /// `μ` for the cone, `(3π/16) μ a` for the torsion; `None` for a push-only contact.
    friction: Option<(f64, f64)>,
}

impl Problem {
    fn new(contacts: &[GraspContact], mu: f64, load: &Load, pivot: Point3<f64>) -> Self {
        let wrench = |r: &Vector3<f64>, f: Vector3<f64>| {
            let m = r.cross(&f);
            Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
        };
        let lever = load.com - pivot;
        let mut target = wrench(&lever, load.force);
        let mut columns = Vec::with_capacity(contacts.len() * 5);
        let mut bounds = Vec::with_capacity(contacts.len());
        for c in contacts {
            let r = c.point - pivot;
            let n = c.normal;
            let first = columns.len();
            columns.push(wrench(&r, n));
            if c.grips() {
                target -= wrench(&r, n * c.squeeze);
                let (t1, t2) = tangents(&n);
                columns.push(-wrench(&r, n));
                columns.push(wrench(&r, t1));
                columns.push(wrench(&r, t2));
                columns.push(Vector6::new(0.0, 0.0, 0.0, n.x, n.y, n.z));
                bounds.push(ContactBounds {
                    first,
                    squeeze: c.squeeze,
                    reserve: c.reserve,
                    friction: Some((mu, TORSION_FACTOR * mu * c.patch_radius)),
                });
            } else {
                bounds.push(ContactBounds {
                    first,
                    squeeze: 0.0,
                    reserve: c.reserve,
                    friction: None,
                });
            }
        }
        let mass = load.mass.max(1e-9);
        let inertia = mass * (load.gyration.powi(2) + lever.norm_squared()).max(1e-12);
        Self {
            wrench_columns: columns,
            target,
            bounds,
            inertia,
            mass,
            force_scale: 1.0 + load.force.norm(),
        }
    }

    /// Whether a residual is zero (within the solver's accuracy).
    fn balanced(&self, residual: &Vector6<f64>) -> bool {
        let k = (self.inertia / self.mass).sqrt();
        let force = residual.fixed_rows::<3>(0).norm();
        let torque = residual.fixed_rows::<3>(3).norm() / k;
        force + torque <= 1e-6 * self.force_scale
    }

    /// Whether the variables satisfy every bound and cone, with a small margin.
    fn admits(&self, x: &[f64]) -> bool {
        let tol = 1e-9 * self.force_scale;
        self.bounds.iter().all(|b| {
            let u = x[b.first];
            if u < -tol || u > b.reserve + tol {
                return false;
            }
            let Some((mu, torsion)) = b.friction else {
                return true;
            };
            let (d, f1, f2, tau) = (
                x[b.first + 1],
                x[b.first + 2],
                x[b.first + 3],
                x[b.first + 4],
            );
            let pressing = b.squeeze - d;
            d >= -tol
                && pressing >= -tol
                && f1.hypot(f2) <= mu * pressing + tol
                && tau.abs() <= torsion * pressing + tol
        })
    }

    /// The last held solution, corrected to this problem by the least-norm change of the
    /// contact variables, if the contacts are laid out as before and the corrected variables
    /// balance the load within every bound and cone. Geometry may have changed: the check is
    /// made on this problem, so passing it proves the grasp holds.
    fn certified(&self, contacts: &[GraspContact], cert: &Certificate) -> Option<Vec<f64>> {
        let same_layout = cert.x.len() == self.wrench_columns.len()
            && cert.layout.len() == contacts.len()
            && cert
                .layout
                .iter()
                .zip(contacts)
                .all(|(&g, c)| g == c.grips());
        if !same_layout {
            return None;
        }
        let supplied = |x: &[f64]| -> Vector6<f64> {
            self.wrench_columns
                .iter()
                .zip(x)
                .map(|(col, x)| col * *x)
                .sum()
        };
        let gap = self.target - supplied(&cert.x);
        let mut gram: Matrix6<f64> = self
            .wrench_columns
            .iter()
            .map(|col| col * col.transpose())
            .sum();
        // A touch of regularisation keeps a rank-deficient map solvable; the balance of the
        // corrected forces is checked below either way.
        let ridge = 1e-12 * gram.trace().max(1e-12);
        gram += Matrix6::identity() * ridge;
        let step = gram.cholesky()?.solve(&gap);
        let x: Vec<f64> = self
            .wrench_columns
            .iter()
            .zip(&cert.x)
            .map(|(col, x)| x + col.dot(&step))
            .collect();
        (self.balanced(&(self.target - supplied(&x))) && self.admits(&x)).then_some(x)
    }

    /// Minimise the weighted residual; returns it and the contact variables.
    fn solve(&self) -> Option<(Vector6<f64>, Vec<f64>)> {
        let nc = self.wrench_columns.len();
        let n = nc + 6;
        let k2 = self.inertia / self.mass;
        // Objective ½ (ΔFᵀΔF + ΔTᵀΔT / k²): Gauss's constraint times the mass.
        let p_diag: Vec<f64> = (0..6).map(|j| if j < 3 { 1.0 } else { 1.0 / k2 }).collect();
        let p = CscMatrix::new(
            n,
            n,
            (0..=n).map(|j| j.saturating_sub(nc)).collect(),
            (nc..n).collect(),
            p_diag,
        );
        let q = vec![0.0; n];
        let mut a = Rows::default();
        // Zero cone: contact wrench + residual = target.
        for r in 0..6 {
            let mut coeffs: Vec<(usize, f64)> = self
                .wrench_columns
                .iter()
                .enumerate()
                .filter(|(_, col)| col[r] != 0.0)
                .map(|(j, col)| (j, col[r]))
                .collect();
            coeffs.push((nc + r, 1.0));
            a.push(&coeffs, self.target[r]);
        }
        let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(6)];
        // Non-negative cone: bounds and torsion (b − A x ≥ 0).
        for bd in &self.bounds {
            let u = bd.first;
            a.push(&[(u, -1.0)], 0.0);
            if bd.reserve.is_finite() {
                a.push(&[(u, 1.0)], bd.reserve);
            }
            if let Some((_, torsion)) = bd.friction {
                let (d, tau) = (u + 1, u + 4);
                a.push(&[(d, -1.0)], 0.0);
                a.push(&[(d, 1.0)], bd.squeeze);
                a.push(&[(tau, 1.0), (d, torsion)], torsion * bd.squeeze);
                a.push(&[(tau, -1.0), (d, torsion)], torsion * bd.squeeze);
            }
        }
        cones.push(NonnegativeConeT(a.b.len() - 6));
        // Second-order cones: (μ (N − d), f1, f2).
        for bd in &self.bounds {
            if let Some((mu, _)) = bd.friction {
                let u = bd.first;
                a.push(&[(u + 1, mu)], mu * bd.squeeze);
                a.push(&[(u + 2, -1.0)], 0.0);
                a.push(&[(u + 3, -1.0)], 0.0);
                cones.push(SecondOrderConeT(3));
            }
        }
        let b = a.b;
        let a = CscMatrix::new_from_triplets(b.len(), n, a.rows, a.cols, a.vals);
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        solver.solve();
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return None;
        }
        let x = &solver.solution.x;
        Some((Vector6::from_column_slice(&x[nc..]), x[..nc].to_vec()))
    }
}

/// The constraint matrix as triplets, and its right-hand side, a row at a time.
#[derive(Default)]
struct Rows {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, coeffs: &[(usize, f64)], rhs: f64) {
        let row = self.b.len();
        for &(c, v) in coeffs {
            self.rows.push(row);
            self.cols.push(c);
            self.vals.push(v);
        }
        self.b.push(rhs);
    }
}

/// Two unit tangents completing `n` to a right-handed frame.
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&seed).normalize();
    (t1, n.cross(&t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    fn finger(at: Point3<f64>, normal: Vector3<f64>, squeeze: f64) -> GraspContact {
        GraspContact {
            point: at,
            normal,
            squeeze,
            reserve: 15.0 - squeeze,
            patch_radius: 0.005,
        }
    }

    /// Two fingers opposed along x, 3 cm either side of the origin.
    fn pinch(squeeze: f64) -> Vec<GraspContact> {
        vec![
            finger(Point3::new(-0.03, 0.0, 0.0), Vector3::x(), squeeze),
            finger(Point3::new(0.03, 0.0, 0.0), -Vector3::x(), squeeze),
        ]
    }

    fn hanging(mass: f64, com: Point3<f64>) -> Load {
        Load {
            force: Vector3::new(0.0, 0.0, mass * G),
            com,
            mass,
            gyration: 0.03,
        }
    }

    fn eval(c: &[GraspContact], mu: f64, load: &Load) -> GraspEvaluation {
        let e = evaluate(c, mu, load, &mut None);
        assert!(!e.solver_failed, "{e:?}");
        e
    }

    #[test]
    fn a_centred_pinch_holds_while_its_cones_carry_the_weight() {
        // Each finger's cone carries μ N = 0.5 · 5 = 2.5 N: 5 N in all holds 0.4 kg (3.9 N)
        // but not 0.6 kg (5.9 N), which slides down.
        let o = Point3::origin();
        assert!(eval(&pinch(5.0), 0.5, &hanging(0.4, o)).holds);
        let e = eval(&pinch(5.0), 0.5, &hanging(0.6, o));
        assert!(!e.holds && !e.carries);
        // At kinetic friction 0.8 · 5 N = 4 N against 5.886 N: a = −1.886 / 0.6.
        assert!(
            (e.slip_acceleration.z + (0.6 * G - 4.0) / 0.6).abs() < 1e-4,
            "slides down: {:?}",
            e.slip_acceleration
        );
        assert!(e.spin_acceleration.norm() < 1e-4, "{e:?}");
    }

    #[test]
    fn friction_comes_from_the_squeeze_not_from_the_drive_limit() {
        // The drives could press 15 N each (3× the squeeze); a model bounded by the limit would
        // hold 1.5 kg. Ours follows the squeeze: doubling it doubles what the pinch holds.
        let o = Point3::origin();
        assert!(!eval(&pinch(5.0), 0.5, &hanging(0.8, o)).holds);
        assert!(eval(&pinch(10.0), 0.5, &hanging(0.8, o)).holds);
    }

    #[test]
    fn a_palm_under_the_object_carries_weight_without_friction() {
        let mut c = pinch(1.0);
        c.push(GraspContact {
            point: Point3::new(0.0, 0.0, -0.03),
            normal: Vector3::z(),
            squeeze: 0.0,
            reserve: f64::INFINITY,
            patch_radius: 0.0,
        });
        assert!(eval(&c, 0.1, &hanging(5.0, Point3::origin())).holds);
    }

    #[test]
    fn no_pressing_finger_is_no_grasp() {
        let c = vec![GraspContact {
            point: Point3::origin(),
            normal: Vector3::z(),
            squeeze: 0.0,
            reserve: f64::INFINITY,
            patch_radius: 0.0,
        }];
        let e = eval(&c, 1.0, &hanging(0.1, Point3::origin()));
        assert!(!e.holds && !e.pressed);
    }

    #[test]
    fn a_pull_along_the_grip_axis_is_taken_by_the_finger_reserve_up_to_its_limit() {
        // A receiver's pull the finger on the −x side must resist by pushing +x: its drive
        // has 10 N in reserve beyond the 5 N squeeze, and the other finger can unload 5 N.
        let pull = |f: f64| Load {
            force: Vector3::new(f, 0.0, 0.0),
            com: Point3::origin(),
            mass: 0.1,
            gyration: 0.03,
        };
        assert!(eval(&pinch(5.0), 0.2, &pull(8.0)).holds);
        let e = eval(&pinch(5.0), 0.2, &pull(30.0));
        assert!(!e.holds);
        assert!(e.slip_acceleration.x < 0.0, "pulled out along −x: {e:?}");
    }

    #[test]
    fn an_off_centre_pinch_turns_about_its_axis_unless_squeezed_hard() {
        // Pinch axis x through the origin; the centre of mass 10 cm out along y: gravity's
        // torque about x is m g 0.1 = 0.294 N·m, and only torsion resists it,
        // 2 · (3π/16) · 0.8 · 0.005 · N.
        let com = Point3::new(0.0, 0.1, 0.0);
        let e = eval(&pinch(5.0), 0.8, &hanging(0.3, com));
        assert!(!e.holds);
        assert!(
            e.carries,
            "the cones carry the weight; only the torque is short: {e:?}"
        );
        assert!(e.slip_acceleration.norm() < 1e-4, "{e:?}");
        let alpha = e.spin_acceleration;
        assert!(
            alpha.x.abs() > 10.0 * alpha.y.abs().max(alpha.z.abs()),
            "turns about the pinch axis: {alpha:?}"
        );
        // (c − q) × F_req = 0.1 ŷ × m g ẑ = +0.294 x̂ must be supplied; the hand falls short,
        // so the object turns the other way (−x): the centre of mass swings down.
        assert!(alpha.x < 0.0, "{alpha:?}");
        assert!(eval(&pinch(5.0), 0.8, &hanging(0.3, Point3::origin())).holds);
        // 0.294 N·m of torsion needs N ≥ 0.294 / (2 · 0.589 · 0.8 · 0.005) ≈ 62 N.
        let mut strong = pinch(70.0);
        for c in &mut strong {
            c.reserve = 10.0;
        }
        assert!(eval(&strong, 0.8, &hanging(0.3, com)).holds);
    }

    #[test]
    fn a_third_contact_off_the_axis_stops_the_turn() {
        let mut c = pinch(5.0);
        c.push(finger(Point3::new(0.0, 0.0, 0.04), -Vector3::z(), 5.0));
        c.push(finger(Point3::new(0.0, 0.0, -0.04), Vector3::z(), 5.0));
        let e = eval(&c, 0.8, &hanging(0.3, Point3::new(0.0, 0.1, 0.0)));
        assert!(e.holds, "{e:?}");
    }

    #[test]
    fn friction_never_acts_along_a_normal() {
        // A pinch at its drive limit (no reserve) and a 7 N pull along the grip axis. A pooled
        // test, |r| ≤ μ Σ N = 1.5 · 10 N, would hold it; but no contact's cone has a part
        // along x, and the most the fingers give along +x is the far finger unloading, 5 N.
        let mut c = pinch(5.0);
        for f in &mut c {
            f.reserve = 0.0;
        }
        let pull = |f: f64| Load {
            force: Vector3::new(f, 0.0, 0.0),
            com: Point3::origin(),
            mass: 0.5,
            gyration: 0.03,
        };
        assert!(eval(&c, 1.5, &pull(4.9)).holds);
        let e = eval(&c, 1.5, &pull(7.0));
        assert!(!e.holds);
        assert!((e.applied.x - 5.0).abs() < 1e-4, "{e:?}");
    }

    #[test]
    fn a_held_certificate_gives_the_solvers_verdict() {
        let contacts = pinch(5.0);
        let mut cert = None;
        let o = Point3::origin();
        assert!(evaluate(&contacts, 0.5, &hanging(0.4, o), &mut cert).holds);
        assert!(cert.is_some(), "a grasp that held leaves a certificate");
        // Certified again under a slightly heavier load: still holds, as the solver says.
        for m in [0.41, 0.45, 0.5] {
            let via_cert = evaluate(&contacts, 0.5, &hanging(m, o), &mut cert);
            let fresh = evaluate(&contacts, 0.5, &hanging(m, o), &mut None);
            assert_eq!(via_cert.holds, fresh.holds, "{m} kg");
        }
        // Too heavy: the certificate does not pass and the solver says it slips.
        assert!(!evaluate(&contacts, 0.5, &hanging(0.6, o), &mut cert).holds);
        assert!(cert.is_none());
    }

    #[test]
    fn tangents_complete_a_right_handed_frame() {
        for n in [
            Vector3::x(),
            Vector3::y(),
            -Vector3::z(),
            Vector3::new(1.0, 2.0, 3.0).normalize(),
        ] {
            let (t1, t2) = tangents(&n);
            assert!((t1.norm() - 1.0).abs() < 1e-12 && (t2.norm() - 1.0).abs() < 1e-12);
            assert!(
                t1.dot(&n).abs() < 1e-12 && t2.dot(&n).abs() < 1e-12 && t1.dot(&t2).abs() < 1e-12
            );
            assert!((t1.cross(&t2) - n).norm() < 1e-12);
        }
    }
}
