//! Tactile cells: pressure from a contact patch.
//!
//! A finger contact of normal force N on an object of stiffness k indents it by δ = N/k; the
//! patch radius follows Hertz, a = √(R δ), widened by the pad's urethane/rubber layer that
//! spreads load (002: sensors cast in VytaFlex 40). Over the patch the pressure is the
//! Hertzian `p(r) = p₀ √(1 − r²/a²)`, `p₀ = 3N / (2π a²)`; each cell reports the pressure at
//! its centre times its sensing area (a force, in N, like calibrated TakkTile values in 002),
//! plus Gaussian noise. Cells are placed in the link frame (z along the link from the joint,
//! y along the joint axis).
//!
//! A real hand's cells ([`TactileInstance`], drawn from the hand's serial number) also read a
//! share of their neighbours' load through the rubber they share ([`CROSSTALK`]), and a few
//! are dead and read nothing ([`DEAD_CELL_RATE`]). Both figures are stated assumptions: 002
//! reports neither.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// TakkTile resolution (002: "resolution of < 0.01 N"), used as the default noise.
pub const TAKKTILE_RESOLUTION: f64 = 0.01;
/// TakkTile pitch on the strip [m] (002: "mounted on a PCB with an 8 mm separation").
pub const TAKKTILE_PITCH: f64 = 0.008;
/// Sensing area of one TakkTile cell [m²] (a ~6 mm barometer port under the rubber).
pub const TAKKTILE_CELL_AREA: f64 = 2.8e-5;
/// Robotiq pad cell pitch [m] (004: 8–9 cells per pad; modelled as 3×3 at 6 mm).
pub const ROBOTIQ_PAD_PITCH: f64 = 0.006;
/// Robotiq pad cell area [m²].
pub const ROBOTIQ_CELL_AREA: f64 = 3.6e-5;
/// Load spreading of the pad layer added to the Hertz radius [m].
pub const PAD_SPREAD: f64 = 0.004;
/// Effective curvature radius of the contact used in a = √(R δ) [m].
pub const CONTACT_CURVATURE: f64 = 0.02;

/// One tactile cell on a finger link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TactileCell {
    /// Link index within the finger.
    pub link: usize,
    /// Distance along the link from its joint [m].
    pub along: f64,
    /// Offset along the joint axis [m].
    pub across: f64,
    /// Sensing area [m²].
    pub area: f64,
}

/// Contact patch radius [m] for force `n` [N] on stiffness `k` [N/m].
pub fn patch_radius(n: f64, k: f64) -> f64 {
    let delta = if k > 0.0 { (n / k).max(0.0) } else { 0.0 };
    (CONTACT_CURVATURE * delta).sqrt() + PAD_SPREAD
}

/// Force [N] read by a cell whose centre is `r` [m] from the centre of a patch of radius `a`
/// carrying normal force `n`.
pub fn cell_force(n: f64, a: f64, r: f64, area: f64) -> f64 {
    if n <= 0.0 || a <= 0.0 || r >= a {
        return 0.0;
    }
    let p0 = 3.0 * n / (2.0 * std::f64::consts::PI * a * a);
    p0 * (1.0 - (r / a).powi(2)).sqrt() * area
}

/// Share of a neighbouring cell's load a cell reads through the shared rubber.
pub const CROSSTALK: f64 = 0.08;
/// Cells whose centres are at most this far apart on the same link are neighbours [m]: the
/// adjacent cells of a TakkTile strip (8 mm), of a Robotiq pad's grid (6 mm, 8.5 mm diagonally)
/// and of the TakkTile kit (5 mm, 7.1 mm diagonally); cells two apart (10-12 mm) are not.
pub const NEIGHBOUR_DISTANCE: f64 = 0.009;
/// Probability that a given cell of a hand is dead.
pub const DEAD_CELL_RATE: f64 = 0.02;

/// One hand's own tactile cells: which are dead, and how much load leaks between neighbours.
#[derive(Debug, Clone, PartialEq)]
pub struct TactileInstance {
    /// Per cell, in the hand's order (finger by finger): reads nothing.
    pub dead: Vec<bool>,
    /// Share of each neighbour's load a cell reads.
    pub crosstalk: f64,
}

impl TactileInstance {
    /// The cells of the hand with serial number `serial`, `cells` of them.
    pub fn draw(serial: u64, cells: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(serial ^ 0x7AC7_11E5);
        Self {
            dead: (0..cells)
                .map(|_| rng.random::<f64>() < DEAD_CELL_RATE)
                .collect(),
            crosstalk: CROSSTALK,
        }
    }

    /// Ideal cells: none dead, no crosstalk.
    pub fn ideal(cells: usize) -> Self {
        Self {
            dead: vec![false; cells],
            crosstalk: 0.0,
        }
    }

    /// What one finger's cells (`cells`, the first of them cell `first` of the hand) report
    /// for the loads `loads` on them, before noise: each its own load plus the crosstalk share
    /// of its neighbours', dead cells nothing.
    pub fn read(&self, first: usize, cells: &[TactileCell], loads: &[f64]) -> Vec<f64> {
        cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if self.dead.get(first + i).copied().unwrap_or(false) {
                    return 0.0;
                }
                let leaked: f64 = cells
                    .iter()
                    .zip(loads)
                    .enumerate()
                    .filter(|(j, (o, _))| {
                        *j != i
                            && o.link == c.link
                            && ((o.along - c.along).powi(2) + (o.across - c.across).powi(2)).sqrt()
                                <= NEIGHBOUR_DISTANCE
                    })
                    .map(|(_, (_, l))| *l)
                    .sum();
                loads[i] + self.crosstalk * leaked
            })
            .collect()
    }
}

/// A strip of `count` cells along a link, starting `first` m from the joint.
pub fn strip(link: usize, first: f64, pitch: f64, count: usize, area: f64) -> Vec<TactileCell> {
    (0..count)
        .map(|i| TactileCell {
            link,
            along: first + pitch * i as f64,
            across: 0.0,
            area,
        })
        .collect()
}

/// A rows × cols grid centred at `centre` along the link.
pub fn grid(
    link: usize,
    centre: f64,
    pitch: f64,
    rows: usize,
    cols: usize,
    area: f64,
) -> Vec<TactileCell> {
    let mut out = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            out.push(TactileCell {
                link,
                along: centre + (r as f64 - (rows as f64 - 1.0) / 2.0) * pitch,
                across: (c as f64 - (cols as f64 - 1.0) / 2.0) * pitch,
                area,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_peaks_at_the_patch_centre_and_vanishes_outside() {
        let a = patch_radius(5.0, 20_000.0);
        let centre = cell_force(5.0, a, 0.0, TAKKTILE_CELL_AREA);
        let off = cell_force(5.0, a, a * 0.7, TAKKTILE_CELL_AREA);
        assert!(centre > off && off > 0.0);
        assert_eq!(cell_force(5.0, a, a * 1.01, TAKKTILE_CELL_AREA), 0.0);
    }

    #[test]
    fn softer_objects_spread_the_same_force_wider() {
        let hard = patch_radius(5.0, 97_286.0);
        let soft = patch_radius(5.0, 156.0);
        assert!(soft > hard);
        // Same force, larger area: lower peak cell force.
        assert!(cell_force(5.0, soft, 0.0, 1e-5) < cell_force(5.0, hard, 0.0, 1e-5));
    }

    #[test]
    fn a_real_cell_reads_a_share_of_its_neighbours_and_a_dead_one_nothing() {
        let cells = strip(0, 0.01, TAKKTILE_PITCH, 4, TAKKTILE_CELL_AREA);
        let loads = [0.0, 1.0, 0.0, 0.0];
        let ideal = TactileInstance::ideal(4).read(0, &cells, &loads);
        assert_eq!(ideal, loads.to_vec());
        let mut real = TactileInstance::ideal(4);
        real.crosstalk = CROSSTALK;
        let r = real.read(0, &cells, &loads);
        // The loaded cell's two neighbours (8 mm) leak; the cell 16 mm away does not.
        assert_eq!(r, vec![CROSSTALK, 1.0, CROSSTALK, 0.0]);
        real.dead[1] = true;
        assert_eq!(real.read(0, &cells, &loads)[1], 0.0);
    }

    #[test]
    fn a_hands_dead_cells_follow_its_serial() {
        let a = TactileInstance::draw(1, 400);
        assert_eq!(a, TactileInstance::draw(1, 400));
        assert_ne!(a.dead, TactileInstance::draw(2, 400).dead);
        let dead = a.dead.iter().filter(|d| **d).count();
        assert!((1..=20).contains(&dead), "{dead} of 400 dead");
    }

    #[test]
    fn the_patch_integrates_to_the_contact_force() {
        // Integrate p over the disc numerically: Σ p dA ≈ N.
        let (n, a) = (3.0, 0.006);
        let h = a / 200.0;
        let mut sum = 0.0;
        let mut x = -a;
        while x < a {
            let mut y = -a;
            while y < a {
                sum += cell_force(n, a, (x * x + y * y).sqrt(), h * h);
                y += h;
            }
            x += h;
        }
        assert!((sum - n).abs() < 0.03 * n, "{sum}");
    }
}
