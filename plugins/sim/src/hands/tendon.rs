//! Tendon-driven fingers (the ReFlex fingers of 002's T42): one tendon runs from the servo's
//! spool over the proximal pin joint (a torsion spring holds it open) and the distal flexure
//! (its own stiffness) to the fingertip. Nothing stops a joint but the springs, the joint
//! limits and what the links press on.
//!
//! Quasi-static. At a tendon excursion s (spool radius × actuator angle) the finger takes
//! the joint angles θ = (θ_P, θ_D) of least elastic energy that the tendon allows:
//!
//! `min E(θ) = ½ k_P θ_P² + ½ k_D θ_D² + Σ_contacts ½ k_c p_c(θ)²  s.t.  r_P θ_P + r_D θ_D = s`
//!
//! (r: the tendon's moment arm at each joint; p_c: how far a link presses into an obstacle;
//! k_c: the pad in series with the object's stiffness, so a foam object deforms under the
//! contact force k_c p_c). The tendon's tension is the multiplier of the constraint, dE/ds.
//! What follows from the torque balance rather than from a rule:
//! - free motion: the joint with the softer spring per moment arm leads (the proximal);
//! - after a proximal contact the distal joint takes up the tendon and wraps until it too
//!   touches: the object is caged;
//! - after a distal-only contact the proximal joint keeps closing while the contact's
//!   moment about the distal joint opens that one back (with the T42 model's moment arms a
//!   fingertip contact above a disc ends with the finger straight, pressing);
//! - the servo stalls where the tension reaches its torque limit over the spool radius;
//!   its load is that tension's share of the limit (what a Dynamixel reports as present
//!   load).
//!
//! The minimisation is one-dimensional along the constraint (θ_P; θ_D follows): from the
//! finger's previous state, a downhill walk brackets the nearest local minimum and
//! golden-section search finds it. The nearest, not the global: E has other minima with
//! the finger on the far side of an object, which it cannot pass through. The tension is
//! the partial derivative of E along the joint the constraint leaves free (the distal,
//! unless it sits at a limit), by central differences.

/// A tendon-driven two-joint finger's transmission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TendonModel {
    /// The tendon's moment arm at the proximal and the distal joint (m).
    pub moment_arms: [f64; 2],
    /// The proximal torsion spring's and the distal flexure's stiffness (N·m/rad); both rest
    /// with the finger open (θ = 0).
    pub joint_stiffness: [f64; 2],
    /// The servo spool's radius (m).
    pub spool_radius: f64,
    /// The servo's torque limit (N·m): the MX-28's stall torque times its torque-limit
    /// register.
    pub torque_limit: f64,
    /// The finger pad's contact stiffness (N/m), in series with the object's.
    pub pad_stiffness: f64,
}

/// The finger's state of least energy at one excursion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Joint angles (rad).
    pub joints: [f64; 2],
    /// Tendon tension (N).
    pub tension: f64,
}

/// Golden-section iterations: a bracket (a few milliradians) shrinks to 0.618³⁰ of itself,
/// under 10⁻⁸ rad.
const GOLDEN_STEPS: usize = 30;
/// First step of the downhill walk that brackets the minimum (rad).
const WALK_STEP: f64 = 1e-3;
/// Step of the central difference that gives the tension (rad).
const DIFF_STEP: f64 = 1e-7;
/// The largest joint motion between two successive equilibria (rad).
pub const MAX_JOINT_STEP: f64 = 0.01;
/// Bisection steps for the stall point within one servo increment.
const STALL_STEPS: usize = 12;

/// From `u0`, walks downhill with doubling steps until `f` rises again or a bound stops
/// the walk: an interval within [lo, hi] holding the local minimum nearest `u0` downhill.
fn bracket(f: &impl Fn(f64) -> f64, u0: f64, lo: f64, hi: f64) -> (f64, f64) {
    let f0 = f(u0);
    let up = f((u0 + WALK_STEP).min(hi));
    let down = f((u0 - WALK_STEP).max(lo));
    if up >= f0 && down >= f0 {
        return ((u0 - WALK_STEP).max(lo), (u0 + WALK_STEP).min(hi));
    }
    let dir = if up < down { 1.0 } else { -1.0 };
    let (mut prev, mut here, mut f_here) = (u0, u0, f0);
    let mut step = WALK_STEP;
    loop {
        let next = (here + dir * step).clamp(lo, hi);
        let f_next = f(next);
        if f_next > f_here || next == here {
            let (a, b) = (prev.min(next), prev.max(next));
            return (a, b);
        }
        prev = here;
        here = next;
        f_here = f_next;
        step *= 2.0;
    }
}

/// The minimum of a unimodal `f` on [a, b], the ends included.
fn golden_section(f: &impl Fn(f64) -> f64, a0: f64, b0: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (a0, b0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_STEPS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    let mut u = 0.5 * (a + b);
    let mut best = f(u);
    for end in [a0, b0] {
        let e = f(end);
        if e < best {
            best = e;
            u = end;
        }
    }
    u
}

impl TendonModel {
    /// The finger's equilibrium at excursion `s` (m) with joint ranges `limits`, where
    /// `contact_energy(θ)` is Σ ½ k_c p_c² of the links at θ, reached from the proximal
    /// angle `start` (the finger's previous state): the local minimum downhill of it, so a
    /// finger never jumps through an object to a lower-energy state beyond. `None` if the
    /// joints cannot take up `s` within their ranges (the tendon would have to stretch: the
    /// servo stalls).
    pub fn equilibrium(
        &self,
        s: f64,
        limits: [(f64, f64); 2],
        start: f64,
        contact_energy: impl Fn([f64; 2]) -> f64,
    ) -> Option<Equilibrium> {
        let [rp, rd] = self.moment_arms;
        let [kp, kd] = self.joint_stiffness;
        let distal = |u: f64| (s - rp * u) / rd;
        // θ_P's range, narrowed so that θ_D stays within its own.
        let from_distal = ((s - rd * limits[1].1) / rp, (s - rd * limits[1].0) / rp);
        let lo = limits[0].0.max(from_distal.0);
        let hi = limits[0].1.min(from_distal.1);
        if lo > hi + 1e-12 {
            return None;
        }
        let hi = hi.max(lo);
        let energy =
            |th: [f64; 2]| 0.5 * kp * th[0] * th[0] + 0.5 * kd * th[1] * th[1] + contact_energy(th);
        let along = |u: f64| energy([u, distal(u)]);
        // Free motion: with no contact the energy along the constraint is a convex quadratic,
        // whose minimum over [lo, hi] is its own clamped. Taken when it touches nothing, nor
        // does the start, and lies within two joint steps of it (so no object between).
        let start = start.clamp(lo, hi);
        let free = self.free_proximal(s).clamp(lo, hi);
        let untouched = |u: f64| contact_energy([u, distal(u)]) == 0.0;
        let u = if (free - start).abs() <= 2.0 * MAX_JOINT_STEP
            && untouched(free)
            && untouched(start)
        {
            free
        } else {
            let (a, b) = bracket(&along, start, lo, hi);
            golden_section(&along, a, b)
        };
        let th = [u, distal(u)];
        // With θ_D at a limit the constraint moves θ_P instead: the tension balances the
        // proximal joint.
        let distal_at_limit = th[1] <= limits[1].0 + 1e-9 || th[1] >= limits[1].1 - 1e-9;
        let h = DIFF_STEP;
        let tension = if distal_at_limit && u > limits[0].0 + 1e-9 && u < limits[0].1 - 1e-9 {
            (energy([u + h, th[1]]) - energy([u - h, th[1]])) / (2.0 * h) / rp
        } else {
            (energy([u, th[1] + h]) - energy([u, th[1] - h])) / (2.0 * h) / rd
        };
        Some(Equilibrium {
            joints: th,
            tension: tension.max(0.0),
        })
    }

    /// The joints in free motion at excursion `s` (m), before joint limits: the springs share
    /// the tendon, T r_j = k_j θ_j with r · θ = s.
    pub fn free_joints(&self, s: f64) -> [f64; 2] {
        [self.free_proximal(s), self.free_distal(s)]
    }

    fn compliance(&self) -> f64 {
        let [rp, rd] = self.moment_arms;
        let [kp, kd] = self.joint_stiffness;
        rp * rp / kp + rd * rd / kd
    }

    fn free_proximal(&self, s: f64) -> f64 {
        s * self.moment_arms[0] / self.joint_stiffness[0] / self.compliance()
    }

    fn free_distal(&self, s: f64) -> f64 {
        s * self.moment_arms[1] / self.joint_stiffness[1] / self.compliance()
    }

    /// The servo's torque at tension `tension` (N·m).
    pub fn torque(&self, tension: f64) -> f64 {
        tension * self.spool_radius
    }

    /// The largest actuator increment (rad) one equilibrium may follow from the last: small
    /// enough that no joint turns more than [`MAX_JOINT_STEP`], so the finger moves
    /// continuously and cannot slip through an object between two solutions.
    pub fn max_substep(&self) -> f64 {
        MAX_JOINT_STEP * self.moment_arms[0].min(self.moment_arms[1]) / self.spool_radius
    }

    /// One servo step from actuator angle `from` towards `to` (rad, already limited to the
    /// servo's speed), the proximal joint at `start`, followed in increments of at most
    /// [`TendonModel::max_substep`]: the farthest angle on the way at which the torque stays
    /// within the limit, with its equilibrium, and whether the limit stopped it. Opening
    /// never stalls. `None` only if the joints cannot take up even `from`'s excursion.
    pub fn advance(
        &self,
        from: f64,
        to: f64,
        limits: [(f64, f64); 2],
        start: f64,
        contact_energy: impl Fn([f64; 2]) -> f64,
    ) -> Option<(f64, Equilibrium, bool)> {
        let closing = to > from;
        let at = |phi: f64, u: f64| {
            self.equilibrium(self.spool_radius * phi, limits, u, &contact_energy)
                .filter(|e| !closing || self.torque(e.tension) <= self.torque_limit)
        };
        let n = ((to - from).abs() / self.max_substep()).ceil().max(1.0) as usize;
        let mut phi = from;
        let mut last: Option<Equilibrium> = None;
        let mut u = start;
        for k in 1..=n {
            let next = from + (to - from) * k as f64 / n as f64;
            if let Some(e) = at(next, u) {
                phi = next;
                u = e.joints[0];
                last = Some(e);
                continue;
            }
            // The limit lies within this increment: bisect for it.
            let (mut ok, mut bad) = (phi, next);
            let mut best = last
                .or_else(|| self.equilibrium(self.spool_radius * phi, limits, u, &contact_energy));
            for _ in 0..STALL_STEPS {
                let mid = 0.5 * (ok + bad);
                match at(mid, u) {
                    Some(e) => {
                        ok = mid;
                        best = Some(e);
                    }
                    None => bad = mid,
                }
            }
            return best.map(|e| (ok, e, true));
        }
        last.map(|e| (phi, e, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: TendonModel = TendonModel {
        moment_arms: [0.010, 0.0025],
        joint_stiffness: [0.02, 0.05],
        spool_radius: 0.004,
        torque_limit: 0.16,
        pad_stiffness: 5000.0,
    };
    const LIMITS: [(f64, f64); 2] = [(0.0, 1.92), (0.0, 1.6)];
    /// Proximal link length (m).
    const L1: f64 = 0.0625;
    /// The pad in series with a rigid object (N/m).
    const K: f64 = 4760.0;

    /// A stiff peg (10⁵ N/m) that only the proximal pad (4 cm from the joint) meets, `x` to
    /// the side of the finger's base in its closing direction.
    fn proximal_peg(x: f64) -> impl Fn([f64; 2]) -> f64 {
        move |th: [f64; 2]| {
            let p = (0.04 * th[0].sin() - x).max(0.0);
            0.5 * 1e5 * p * p
        }
    }

    /// Penetration of a link (segment from `a` along angle `phi`, length `len`, capsule
    /// radius 9 mm) into a disc of radius `r` at `c`.
    fn into_disc(a: (f64, f64), phi: f64, len: f64, c: (f64, f64), r: f64) -> f64 {
        let d = (phi.sin(), phi.cos());
        let t = (((c.0 - a.0) * d.0 + (c.1 - a.1) * d.1) / len).clamp(0.0, 1.0) * len;
        let q = (a.0 + t * d.0, a.1 + t * d.1);
        let dist = ((c.0 - q.0).powi(2) + (c.1 - q.1).powi(2)).sqrt();
        (r + 0.009 - dist).max(0.0)
    }

    /// A disc `r` at `c` against both links (proximal 6.25 cm, distal 4.5 cm).
    fn disc(c: (f64, f64), r: f64) -> impl Fn([f64; 2]) -> f64 {
        move |th: [f64; 2]| {
            let p1 = into_disc((0.0, 0.0), th[0], L1, c, r);
            let knuckle = (L1 * th[0].sin(), L1 * th[0].cos());
            let p2 = into_disc(knuckle, th[0] + th[1], 0.045, c, r);
            0.5 * K * (p1 * p1 + p2 * p2)
        }
    }

    /// Closes the finger with its servo on `energy` to the full stroke in servo steps of
    /// 0.01 rad; returns every step's joints, torque and whether it stalled.
    fn close(energy: impl Fn([f64; 2]) -> f64) -> Vec<(Equilibrium, bool)> {
        let (mut phi, mut u) = (0.0, 0.0);
        (1..=471)
            .map(|k| {
                let to = 0.01 * k as f64;
                let (p, e, stalled) = MODEL.advance(phi, to, LIMITS, u, &energy).unwrap();
                (phi, u) = (p, e.joints[0]);
                (e, stalled)
            })
            .collect()
    }

    #[test]
    fn a_finger_wraps_round_a_proximal_contact_and_cages_the_object() {
        let (c, r) = ((0.03, 0.04), 0.02);
        let steps = close(disc(c, r));
        let proximal = |e: &Equilibrium| into_disc((0.0, 0.0), e.joints[0], L1, c, r);
        let distal = |e: &Equilibrium| {
            let knuckle = (L1 * e.joints[0].sin(), L1 * e.joints[0].cos());
            into_disc(knuckle, e.joints[0] + e.joints[1], 0.045, c, r)
        };
        let first = steps.iter().position(|(e, _)| proximal(e) > 0.0).unwrap();
        let (end, stalled) = steps.last().unwrap();
        assert!(
            distal(&steps[first].0) == 0.0,
            "the proximal link touches first"
        );
        assert!(*stalled && (MODEL.torque(end.tension) - MODEL.torque_limit).abs() < 1e-3);
        assert!(proximal(end) > 0.0 && distal(end) > 0.0, "caged: {end:?}");
        assert!(
            end.joints[1] > steps[first].0.joints[1] + 0.5,
            "the distal joint wrapped"
        );
        // No link ever went through the disc.
        assert!(
            steps
                .iter()
                .all(|(e, _)| proximal(e) < 0.005 && distal(e) < 0.005)
        );
    }

    #[test]
    fn after_a_distal_only_contact_the_proximal_joint_keeps_closing() {
        let (c, r) = ((0.04, 0.08), 0.02);
        let steps = close(disc(c, r));
        let distal = |e: &Equilibrium| {
            let knuckle = (L1 * e.joints[0].sin(), L1 * e.joints[0].cos());
            into_disc(knuckle, e.joints[0] + e.joints[1], 0.045, c, r)
        };
        let first = steps.iter().position(|(e, _)| distal(e) > 0.0).unwrap();
        let (end, stalled) = steps.last().unwrap();
        assert!(*stalled);
        // Where the old rule stopped every joint nearer the palm, the proximal joint closes on
        // and the distal one gives way (the contact's moment about it), here until the distal
        // link is straight and the servo stalls: with these moment arms a fingertip contact
        // above the object's middle ends in a straight-finger press, not a wrap.
        assert!(
            end.joints[0] > steps[first].0.joints[0] + 0.005,
            "{:?} {end:?}",
            steps[first]
        );
        assert!(end.joints[1] < steps[first - 1].0.joints[1]);
    }

    #[test]
    fn in_free_motion_the_springs_share_the_tendon_and_the_proximal_joint_leads() {
        let s = 0.005;
        let e = MODEL.equilibrium(s, LIMITS, 0.0, |_| 0.0).unwrap();
        let [rp, rd] = MODEL.moment_arms;
        let [kp, kd] = MODEL.joint_stiffness;
        // T r_j = k_j θ_j at both joints, and r · θ = s.
        let t = s / (rp * rp / kp + rd * rd / kd);
        assert!((e.joints[0] - t * rp / kp).abs() < 1e-7, "{e:?}");
        assert!((e.joints[1] - t * rd / kd).abs() < 1e-7, "{e:?}");
        assert!((e.tension - t).abs() < 1e-4 * t, "{} vs {t}", e.tension);
        assert!(e.joints[0] > 5.0 * e.joints[1]);
    }

    #[test]
    fn after_a_proximal_contact_the_distal_joint_takes_up_the_tendon() {
        let peg = proximal_peg(0.02);
        let touch = 0.5f64.asin();
        let before = MODEL.equilibrium(0.0055, LIMITS, 0.0, &peg).unwrap();
        let after = MODEL.equilibrium(0.0075, LIMITS, 0.0, &peg).unwrap();
        assert!(
            before.joints[0] > touch && before.joints[0] < touch + 0.01,
            "{before:?}"
        );
        assert!((after.joints[0] - before.joints[0]).abs() < 0.01);
        assert!(
            after.joints[1] - before.joints[1] > 0.5,
            "{before:?} {after:?}"
        );
        assert!(after.tension > before.tension);
    }

    #[test]
    fn the_servo_stalls_where_the_tension_reaches_its_torque_limit() {
        let peg = proximal_peg(0.02);
        let (phi, e, stalled) = MODEL.advance(1.0, 4.0, LIMITS, 0.5, &peg).unwrap();
        assert!(stalled, "{phi} {e:?}");
        assert!(phi > 1.0 && phi < 4.0);
        assert!(
            (MODEL.torque(e.tension) - MODEL.torque_limit).abs() < 0.01,
            "{e:?}"
        );
        // Free of the peg the same step goes all the way.
        let (phi, _, stalled) = MODEL.advance(0.1, 0.2, LIMITS, 0.0, |_| 0.0).unwrap();
        assert!(!stalled && phi == 0.2);
    }

    #[test]
    fn a_softer_object_is_pressed_deeper_for_the_same_excursion() {
        let peg = |k: f64| {
            move |th: [f64; 2]| {
                let p = (0.04 * th[0].sin() - 0.02).max(0.0);
                0.5 * k * p * p
            }
        };
        let hard = MODEL.equilibrium(0.009, LIMITS, 0.0, peg(1e5)).unwrap();
        let soft = MODEL.equilibrium(0.009, LIMITS, 0.0, peg(300.0)).unwrap();
        assert!(soft.joints[0] > hard.joints[0] + 0.05, "{soft:?} {hard:?}");
    }
}
