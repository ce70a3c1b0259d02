//! Palm optical mouse sensor (003 §4.2: Agilent ADNS-2051, 400 cpi, 1500 frames/s, read as a
//! USB mouse at f = 100 Hz). It counts the motion of the surface in front of it:
//! `counts = displacement / 0.0254 · cpi`, accumulated with sub-count remainders, read and
//! cleared by the driver. Failure modes from 003 §4.5: it idles after a while without motion
//! and the first motion only wakes it (that motion is lost), and it reads nothing when the
//! surface is more than a few mm away — or too glossy to have texture.
//!
//! Count noise: while it tracks a moving surface, each step adds a Gaussian error to the
//! accumulated (sub-count) motion, of standard deviation `noise` counts per
//! [`NOISE_PERIOD`] (one 100 Hz read of 003) — a random walk, so a read spanning T seconds
//! of tracking carries σ·√(T / 10 ms). Nothing is drawn (and nothing counted) beyond range,
//! on glossy surfaces, while idle or waking, or over a still surface (the chip's frame
//! correlation does not move), nor when `noise` is 0.

use nalgebra::Vector2;
use rand::Rng;

use crate::sensors::noise::gaussian;

/// ADNS-2051 resolution used in 003 [counts per inch].
pub const ADNS2051_CPI: f64 = 400.0;
/// Largest lift at which it still tracks [m] (003: "nothing beyond a few mm") [assumption: 3 mm].
pub const TRACKING_RANGE: f64 = 0.003;
/// Time without motion before it idles [s] (ADNS-2051 rest mode after ~1 s [recall]).
pub const IDLE_AFTER: f64 = 1.0;
/// Time from the first motion to tracking again [s] (wake-up; motion meanwhile is lost).
pub const WAKE_LATENCY: f64 = 0.05;
/// Surface texture below which the sensor loses tracking (glossy surfaces).
pub const MIN_TEXTURE: f64 = 0.2;
/// Per-read delta saturates at the 8-bit signed register range (ADNS-2051 Delta_X/Y).
pub const DELTA_LIMIT: i32 = 127;
/// Metres per inch.
pub const METRES_PER_INCH: f64 = 0.0254;
/// Default count noise: σ [counts] per [`NOISE_PERIOD`] of tracking [assumption: half a
/// count per read — at 400 cpi, 32 µm — for a chip that correlates 15 frames per read].
pub const DEFAULT_NOISE_COUNTS: f64 = 0.5;
/// Tracking time over which the count noise has its configured σ [s] (one read at 003's
/// 100 Hz).
pub const NOISE_PERIOD: f64 = 0.01;

/// Power state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MouseState {
    /// Tracking.
    Awake,
    /// Idle: the next motion starts waking it.
    Asleep,
    /// Waking up; motion is not counted until `WAKE_LATENCY` has passed.
    Waking,
}

/// The sensor's state.
#[derive(Debug, Clone, PartialEq)]
pub struct MouseSensor {
    /// Resolution [cpi].
    pub cpi: f64,
    /// Tracking range [m].
    pub range: f64,
    /// Idle timeout [s].
    pub idle_after: f64,
    /// Count noise: σ [counts] per [`NOISE_PERIOD`] of tracking, on each axis.
    pub noise: f64,
    /// Power state.
    pub state: MouseState,
    still: f64,
    waking: f64,
    residual: Vector2<f64>,
    pending: (i32, i32),
}

impl MouseSensor {
    /// A sensor, awake, without count noise.
    pub fn new(cpi: f64, range: f64, idle_after: f64) -> Self {
        Self {
            cpi,
            range,
            idle_after,
            noise: 0.0,
            state: MouseState::Awake,
            still: 0.0,
            waking: 0.0,
            residual: Vector2::zeros(),
            pending: (0, 0),
        }
    }

    /// Advance by `dt` with the surface in front of it having moved by `displacement` [m]
    /// in the sensor plane, at `distance` [m] with `texture`; `None` if no surface in view.
    /// Count noise is drawn from `rng` (x, then y) only while it counts a moving surface and
    /// `noise > 0`.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        dt: f64,
        surface: Option<(Vector2<f64>, f64, f64)>,
        rng: &mut R,
    ) {
        let trackable = surface.filter(|(_, d, tex)| *d <= self.range && *tex >= MIN_TEXTURE);
        let moving = trackable.is_some_and(|(dx, _, _)| dx.norm() > 1e-9);
        match self.state {
            MouseState::Asleep => {
                if moving {
                    self.state = MouseState::Waking;
                    self.waking = 0.0;
                }
                return;
            }
            MouseState::Waking => {
                self.waking += dt;
                if self.waking >= WAKE_LATENCY {
                    self.state = MouseState::Awake;
                    self.still = 0.0;
                }
                return;
            }
            MouseState::Awake => {}
        }
        if moving {
            self.still = 0.0;
        } else {
            self.still += dt;
            if self.still >= self.idle_after {
                self.state = MouseState::Asleep;
                self.residual = Vector2::zeros();
            }
        }
        if let Some((dx, _, _)) = trackable {
            self.residual += dx / METRES_PER_INCH * self.cpi;
            if moving && self.noise > 0.0 {
                let sigma = self.noise * (dt / NOISE_PERIOD).sqrt();
                let nx = gaussian(rng, sigma);
                let ny = gaussian(rng, sigma);
                self.residual += Vector2::new(nx, ny);
            }
            let cx = self.residual.x.trunc();
            let cy = self.residual.y.trunc();
            self.residual.x -= cx;
            self.residual.y -= cy;
            self.pending.0 = self.pending.0.saturating_add(cx as i32);
            self.pending.1 = self.pending.1.saturating_add(cy as i32);
        }
    }

    /// Read and clear the counts since the last read (saturating at ±127 like the chip's
    /// delta registers).
    pub fn take_counts(&mut self) -> (i32, i32) {
        let out = (
            self.pending.0.clamp(-DELTA_LIMIT, DELTA_LIMIT),
            self.pending.1.clamp(-DELTA_LIMIT, DELTA_LIMIT),
        );
        self.pending = (0, 0);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn rng() -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(3)
    }

    fn surface(dx: f64) -> Option<(Vector2<f64>, f64, f64)> {
        Some((Vector2::new(dx, 0.0), 0.001, 0.8))
    }

    #[test]
    fn counts_follow_the_cpi() {
        let mut r = rng();
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, IDLE_AFTER);
        // 10 steps of 0.254 mm = 2.54 mm = 0.1 inch → 40 counts.
        for _ in 0..10 {
            m.step(0.001, surface(0.000254), &mut r);
        }
        assert_eq!(m.take_counts(), (40, 0));
        assert_eq!(m.take_counts(), (0, 0), "reading clears");
    }

    #[test]
    fn no_reading_beyond_its_range_or_on_glossy_surfaces() {
        let mut r = rng();
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, IDLE_AFTER);
        m.step(0.001, Some((Vector2::new(0.01, 0.0), 0.01, 0.8)), &mut r);
        m.step(0.001, Some((Vector2::new(0.01, 0.0), 0.001, 0.05)), &mut r);
        assert_eq!(m.take_counts(), (0, 0));
    }

    #[test]
    fn idle_sensor_loses_the_first_motion() {
        let mut r = rng();
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, 0.5);
        for _ in 0..600 {
            m.step(0.001, surface(0.0), &mut r);
        }
        assert_eq!(m.state, MouseState::Asleep);
        // 40 ms of motion while waking: lost.
        for _ in 0..40 {
            m.step(0.001, surface(0.001), &mut r);
        }
        assert_eq!(m.take_counts(), (0, 0));
        // After the wake latency it counts again.
        for _ in 0..20 {
            m.step(0.001, surface(0.001), &mut r);
        }
        assert!(m.take_counts().0 > 0);
    }

    #[test]
    fn a_fast_surface_saturates_the_delta_register() {
        let mut r = rng();
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, IDLE_AFTER);
        m.step(0.01, surface(0.05), &mut r); // 5 cm in one read: 787 counts
        assert_eq!(m.take_counts(), (DELTA_LIMIT, 0));
    }

    /// Reads at 003's 100 Hz (5 steps of 2 ms) of a surface moving 4 counts per read.
    fn noisy_reads(noise: f64, n: usize, r: &mut ChaCha8Rng) -> Vec<i32> {
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, IDLE_AFTER);
        m.noise = noise;
        (0..n)
            .map(|_| {
                for _ in 0..5 {
                    m.step(0.002, surface(0.254e-3 / 5.0), r);
                }
                m.take_counts().0
            })
            .collect()
    }

    #[test]
    fn count_noise_has_its_configured_spread_per_read() {
        let mut r = rng();
        let sigma = 5.0;
        let n = 20_000;
        let reads = noisy_reads(sigma, n, &mut r);
        let mean = reads.iter().map(|&c| f64::from(c)).sum::<f64>() / n as f64;
        let var = reads
            .iter()
            .map(|&c| (f64::from(c) - mean).powi(2))
            .sum::<f64>()
            / n as f64;
        // Per-read counts carry the noise plus the change of the sub-count remainder
        // (< 1 count), so the spread is σ to within a few per cent.
        assert!((mean - 4.0).abs() < 0.1, "mean {mean}");
        assert!(
            (var.sqrt() - sigma).abs() < 0.04 * sigma,
            "spread {} vs σ {sigma}",
            var.sqrt()
        );
    }

    #[test]
    fn zero_noise_gives_the_exact_counts_and_draws_nothing() {
        let mut r = rng();
        let reads = noisy_reads(0.0, 1000, &mut r);
        assert!(reads.iter().all(|&c| c == 4), "{reads:?}");
        assert_eq!(r.get_word_pos(), rng().get_word_pos(), "no draw at σ = 0");
    }

    #[test]
    fn no_noise_beyond_range_when_idle_or_still() {
        let mut r = rng();
        let mut m = MouseSensor::new(400.0, TRACKING_RANGE, 0.5);
        m.noise = 5.0;
        // Out of range, glossy, no surface, still surface: nothing counted, nothing drawn.
        for _ in 0..100 {
            m.step(0.002, Some((Vector2::new(1e-4, 0.0), 0.01, 0.8)), &mut r);
            m.step(0.002, Some((Vector2::new(1e-4, 0.0), 0.001, 0.05)), &mut r);
            m.step(0.002, None, &mut r);
        }
        for _ in 0..400 {
            m.step(0.002, surface(0.0), &mut r);
        }
        assert_eq!(m.state, MouseState::Asleep);
        assert_eq!(m.take_counts(), (0, 0));
        assert_eq!(r.get_word_pos(), rng().get_word_pos());
        // Waking: the motion is lost, and so is its noise.
        for _ in 0..20 {
            m.step(0.002, surface(1e-4), &mut r);
        }
        assert_eq!(m.take_counts(), (0, 0));
        assert_eq!(r.get_word_pos(), rng().get_word_pos());
        // Awake (after the 50 ms wake latency) and moving: noise is drawn.
        for _ in 0..30 {
            m.step(0.002, surface(1e-4), &mut r);
        }
        assert_ne!(r.get_word_pos(), rng().get_word_pos());
    }
}
