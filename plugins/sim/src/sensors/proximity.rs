//! Fingertip optical proximity sensor (000 §III: Vishay TCND5000 emitter/detector pairs,
//! 950 nm, range 2–40 mm, 10-bit ADC, ambient light removed by background subtraction).
//!
//! Response vs distance (000 Fig. 2): rises steeply in the near field, where the emitter and
//! detector cones barely overlap, peaks a few mm out, and falls off roughly as 1/d² in the
//! far field. An ideal pair reads, over a centre ray and four rays at [`CONE_HALF_ANGLE`],
//!
//! `o = PEAK_COUNTS · R(d) · cos φ · (ρ + S(φ))`, with `R(d) = (1 − exp(−(d/d_n)³)) / (d + d_0)²`
//! normalised to a peak of 1,
//!
//! where d is the distance from the sensor element, which sits [`INSET`] behind the pad (000:
//! inset so the useful range is the far field), ρ the surface's Lambertian reflectivity
//! relative to the reference card, φ the incidence angle, and `S(φ)` a specular lobe
//! ([`Surface::gloss`], Beckmann roughness): glossy plastic reads brighter than its matte
//! brightness face-on and falls off faster with tilt, which a reference model scaled by one
//! peak value (000 §III-A) cannot represent (000: "high-reflectance surfaces tended to do
//! worse than matte").
//!
//! What a real hand adds to the ideal pair:
//! - **its own sensors** ([`SensorInstance`], drawn from the hand's serial number): a gain per
//!   pair (LED and photodiode spread, 10%), so a calibration belongs to the hand it was
//!   recorded on;
//! - **ambient IR and the ADC** ([`read_pair`]): the emitter-on and emitter-off reads each see
//!   the ambient level, with flicker between them and shot noise, each clipped to 10 bits
//!   before the subtraction — a bright surface under bright ambient light saturates below
//!   1023.
//!
//! Stated assumptions (no data-sheet figure at hand): the gain spread, the ambient level and
//! its flicker, the shot-noise scale, the default roughness. Not modelled yet: the
//! emitter/detector baseline as geometry (the near field is the `R(d)` curve), per-pair
//! offsets (light reflected inside the window) and multiplexer crosstalk. A version with all
//! three exists on the branch `wip-baseline-optics`; the leaves do not yet learn a sensor's
//! dark level, and with it PreTouchClose takes a transparent cup's offsets for a surface and
//! MeasureReflectivity's plateau test stops on the table a wide beam sees. The pairs fire
//! one at a time (000: "pulsed in sequence"), so one pair's light does not reach another
//! pair's primary reading; the optical crosstalk 000 measured is between those readings,
//! which the hand does not report (000 uses only the primary values).

use std::sync::OnceLock;

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::noise::gaussian;

/// 10-bit ADC full scale.
pub const ADC_MAX: u16 = 1023;
/// Sensor inset behind the finger pad [m] (000: inset so touching is already far field).
pub const INSET: f64 = 0.004;
/// Largest distance worth casting for [m] (TCND5000 range 2–40 mm, plus margin).
pub const MAX_RANGE: f64 = 0.06;
/// Near-field scale d_n [m]: where the cones begin to overlap.
pub const NEAR_FIELD_SCALE: f64 = 0.003;
/// Far-field offset d_0 [m] of the 1/(d + d_0)² falloff.
pub const FAR_FIELD_OFFSET: f64 = 0.001;
/// Half angle of the detector cone [rad].
pub const CONE_HALF_ANGLE: f64 = 0.14;
/// Reading of an ideal pair at its response peak in front of the reference card (ρ = 1,
/// matte) at normal incidence, leaving head-room under 10 bits.
pub const PEAK_COUNTS: f64 = 950.0;
/// Default read noise, standard deviation in counts (two ADC reads).
pub const DEFAULT_NOISE_COUNTS: f64 = 2.0;
/// Default ambient IR at the detector, in counts (an indoor lab: below a tenth of the range).
pub const DEFAULT_AMBIENT_COUNTS: f64 = 40.0;
/// Relative change of the ambient level between the emitter-on and -off reads (mains
/// flicker over the read interval), standard deviation.
pub const AMBIENT_FLICKER: f64 = 0.03;
/// Shot noise: variance in counts² per count of light on the detector.
pub const SHOT_NOISE: f64 = 0.01;
/// Default Beckmann roughness (rms slope) of a glossy surface's specular lobe.
pub const DEFAULT_ROUGHNESS: f64 = 0.15;

/// What a surface does to the sensor's light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Lambertian reflectivity relative to the reference card (1).
    pub reflectivity: f64,
    /// Specular albedo (0 matte; ≈ 0.04 plastic face-on; ≈ 0.9 polished metal).
    pub gloss: f64,
    /// Beckmann roughness of the specular lobe (rms slope, > 0).
    pub roughness: f64,
}

impl Surface {
    /// A matte surface of reflectivity `reflectivity`.
    pub fn matte(reflectivity: f64) -> Self {
        Self {
            reflectivity,
            gloss: 0.0,
            roughness: DEFAULT_ROUGHNESS,
        }
    }
}

/// Where an emitter ray meets a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray [m].
    pub distance: f64,
    /// Surface normal at the hit (unit, facing the ray).
    pub normal: Vector3<f64>,
    /// The surface's optics.
    pub surface: Surface,
}

/// One emitter/detector pair in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// The sensor element.
    pub origin: Point3<f64>,
    /// Its viewing axis (unit).
    pub axis: Vector3<f64>,
}

fn raw(d: f64) -> f64 {
    let d = d.max(0.0);
    (1.0 - (-(d / NEAR_FIELD_SCALE).powi(3)).exp()) / (d + FAR_FIELD_OFFSET).powi(2)
}

/// Distance of the response peak and the peak's raw value, found once numerically.
fn peak() -> (f64, f64) {
    static PEAK: OnceLock<(f64, f64)> = OnceLock::new();
    *PEAK.get_or_init(|| {
        let mut best = (0.0, 0.0);
        for i in 1..=20_000 {
            let d = i as f64 * 1e-6; // 0..20 mm in 1 µm steps
            let r = raw(d);
            if r > best.1 {
                best = (d, r);
            }
        }
        best
    })
}

/// Distance from the sensor element at which the response peaks [m].
pub fn peak_distance() -> f64 {
    peak().0
}

/// Normalised response R(d) ∈ [0, 1] at distance `d` from the sensor element [m].
pub fn response(d: f64) -> f64 {
    if !d.is_finite() || d < 0.0 {
        return 0.0;
    }
    raw(d) / peak().1
}

/// Beckmann distribution of microfacet normals at angle `delta` off the surface normal.
fn beckmann(delta: f64, m: f64) -> f64 {
    let c = delta.cos();
    if c <= 0.0 {
        return 0.0;
    }
    let t2 = (1.0 - c * c) / (c * c);
    (-t2 / (m * m)).exp() / (std::f64::consts::PI * m * m * c.powi(4))
}

/// What a surface returns relative to the reference card at incidence `incidence`, seen back
/// along the ray: its Lambertian reflectivity plus its specular lobe.
pub fn surface_return(surface: &Surface, incidence: f64) -> f64 {
    let mut r = surface.reflectivity.max(0.0);
    if surface.gloss > 0.0 {
        let c = incidence.cos().max(0.05);
        r +=
            std::f64::consts::PI * surface.gloss * beckmann(incidence, surface.roughness.max(1e-3))
                / (4.0 * c * c);
    }
    r
}

/// The pair's reading in counts of an ideal sensor (unit gain, no ambient light, no noise,
/// not clipped): `cast(origin, direction)` finds what a ray meets within [`MAX_RANGE`].
pub fn ideal_counts(
    pair: &Pair,
    mut cast: impl FnMut(&Point3<f64>, &Vector3<f64>) -> Option<Hit>,
) -> f64 {
    let axis = pair.axis;
    let perp1 = axis
        .cross(&if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let perp2 = axis.cross(&perp1);
    let (s, c) = CONE_HALF_ANGLE.sin_cos();
    let rays = [
        (axis, 0.4),
        ((axis * c + perp1 * s).normalize(), 0.15),
        ((axis * c - perp1 * s).normalize(), 0.15),
        ((axis * c + perp2 * s).normalize(), 0.15),
        ((axis * c - perp2 * s).normalize(), 0.15),
    ];
    let mut total = 0.0;
    for (dir, w) in rays {
        if let Some(h) = cast(&pair.origin, &dir) {
            let inc = (-h.normal.dot(&dir)).clamp(-1.0, 1.0).acos();
            total += w
                * PEAK_COUNTS
                * response(h.distance)
                * inc.cos().max(0.0)
                * surface_return(&h.surface, inc);
        }
    }
    total
}

/// One hand's own proximity sensors: how each pair departs from the ideal one.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorInstance {
    /// Per pair, in the hand's order (finger by finger): the gain.
    pub gain: Vec<f64>,
}

impl SensorInstance {
    /// The sensors of the hand with serial number `serial`, `pairs` of them: the same serial
    /// always gives the same sensors (calibrate a hand once, use the calibration on it).
    pub fn draw(serial: u64, pairs: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(serial ^ 0x5EED_0F0B_71CA);
        let gain = (0..pairs)
            .map(|_| (0.1 * super::noise::standard_normal(&mut rng)).exp())
            .collect();
        Self { gain }
    }

    /// An ideal hand: unit gains.
    pub fn ideal(pairs: usize) -> Self {
        Self {
            gain: vec![1.0; pairs],
        }
    }

    /// The gain of pair `pair` (1 for a pair the hand does not have).
    pub fn gain(&self, pair: usize) -> f64 {
        self.gain.get(pair).copied().unwrap_or(1.0)
    }
}

/// One background-subtracted reading of a channel carrying `signal` counts of emitter light
/// under `ambient` counts of ambient IR: the emitter-on and -off reads, each with read noise
/// (`noise`, the two reads' combined σ), shot noise and the ambient's flicker, each clipped
/// to the 10-bit range, then subtracted. Shot noise and flicker scale with `noise` over
/// [`DEFAULT_NOISE_COUNTS`], so `noise` 0 is a noise-free sensor (for tests).
pub fn read_pair<R: Rng + ?Sized>(rng: &mut R, signal: f64, ambient: f64, noise: f64) -> u16 {
    let k = noise / DEFAULT_NOISE_COUNTS;
    let read = |rng: &mut R, light: f64| {
        let sigma = (0.5 * noise * noise + k * k * SHOT_NOISE * light.max(0.0)).sqrt();
        (light + gaussian(rng, sigma))
            .round()
            .clamp(0.0, ADC_MAX as f64)
    };
    let ambient_on = ambient * (1.0 + gaussian(rng, k * AMBIENT_FLICKER));
    let on = read(rng, signal.max(0.0) + ambient_on.max(0.0));
    let off = read(rng, ambient.max(0.0));
    (on - off).max(0.0) as u16
}

/// A sensor's mounting on a finger link (link frame: z along the link, x the pad normal
/// pointing out of the finger's inner face).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProximityMount {
    /// Which link of the finger.
    pub link: usize,
    /// Position in the link frame [m].
    pub position: nalgebra::Vector3<f64>,
    /// Viewing direction in the link frame (unit).
    pub direction: nalgebra::Vector3<f64>,
}

impl ProximityMount {
    /// The pair in the world when its link is at `link` (world pose).
    pub fn pair_in(&self, link: &nalgebra::Isometry3<f64>) -> Pair {
        Pair {
            origin: link * Point3::from(self.position),
            axis: (link.rotation * self.direction).normalize(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ray from `o` along `dir` against the plane z = `d` facing −z.
    fn plane_hit(o: &Point3<f64>, dir: &Vector3<f64>, d: f64, surface: Surface) -> Option<Hit> {
        if dir.z <= 1e-9 {
            return None;
        }
        let t = (d - o.z) / dir.z;
        (t > 0.0 && t <= MAX_RANGE).then_some(Hit {
            distance: t,
            normal: -Vector3::z(),
            surface,
        })
    }

    fn square(d: f64, surface: Surface) -> f64 {
        let pair = Pair {
            origin: Point3::origin(),
            axis: Vector3::z(),
        };
        ideal_counts(&pair, |o: &Point3<f64>, dir: &Vector3<f64>| {
            plane_hit(o, dir, d, surface)
        })
    }

    fn tilted(d: f64, tilt: f64, surface: Surface) -> f64 {
        let pair = Pair {
            origin: Point3::origin(),
            axis: Vector3::z(),
        };
        let n = Vector3::new(tilt.sin(), 0.0, -tilt.cos());
        let p0 = Point3::new(0.0, 0.0, d);
        ideal_counts(&pair, |o: &Point3<f64>, dir: &Vector3<f64>| {
            let den = n.dot(dir);
            if den >= -1e-9 {
                return None;
            }
            let t = n.dot(&(p0 - o)) / den;
            (t > 0.0 && t <= MAX_RANGE).then_some(Hit {
                distance: t,
                normal: n,
                surface,
            })
        })
    }

    #[test]
    fn response_rises_in_the_near_field_and_peaks_a_few_mm_out() {
        let dp = peak_distance();
        assert!(dp > 0.002 && dp < 0.008, "peak at {dp} m");
        assert!(response(0.0005) < 0.2 * response(dp));
        assert!(response(dp * 0.5) < response(dp));
        assert!((response(dp) - 1.0).abs() < 1e-9);
        // The inset puts the pad past the peak: monotone falling over the useful range.
        let m = Surface::matte(1.0);
        assert!(square(INSET, m) > square(INSET + 0.005, m));
    }

    #[test]
    fn far_field_falls_off_about_as_inverse_square() {
        let m = Surface::matte(1.0);
        // Between 20 and 40 mm the ratio is close to (20+1)²/(40+1)² ≈ 0.26.
        let ratio = square(0.040, m) / square(0.020, m);
        assert!(ratio > 0.24 && ratio < 0.29, "{ratio}");
    }

    #[test]
    fn matte_reading_scales_with_reflectivity_and_falls_with_tilt() {
        let a = square(0.015, Surface::matte(1.0));
        assert!((square(0.015, Surface::matte(0.5)) - a / 2.0).abs() < 1e-9);
        let t = tilted(0.015, 0.6, Surface::matte(1.0));
        assert!(t < a && t > 0.7 * a, "{t} vs {a}");
        assert_eq!(square(0.015, Surface::matte(0.0)), 0.0);
    }

    #[test]
    fn a_glossy_surface_is_bright_face_on_and_falls_off_fast_with_tilt() {
        let gloss = Surface {
            reflectivity: 0.5,
            gloss: 0.04,
            roughness: 0.15,
        };
        let matte = Surface::matte(0.5);
        // Face-on the lobe adds to the diffuse return; turned 30° its share is gone.
        let (g0, m0) = (square(0.02, gloss), square(0.02, matte));
        assert!(g0 > 1.3 * m0, "{g0} vs {m0}");
        let (g30, m30) = (tilted(0.02, 0.5, gloss), tilted(0.02, 0.5, matte));
        assert!(g30 < 1.06 * m30, "{g30} vs {m30}");
        // So no single scale maps the glossy readings onto the matte ones.
        assert!(g0 / m0 > 1.25 * (g30 / m30));
    }

    #[test]
    fn the_same_serial_gives_the_same_sensors_and_another_serial_others() {
        let a = SensorInstance::draw(1, 12);
        assert_eq!(a, SensorInstance::draw(1, 12));
        let b = SensorInstance::draw(2, 12);
        assert_ne!(a, b);
        assert!(a.gain.iter().all(|g| *g > 0.6 && *g < 1.6));
    }

    #[test]
    fn ambient_light_is_subtracted_but_saturates_the_emitter_on_read() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 2000;
        let mean = |rng: &mut ChaCha8Rng, s: f64, a: f64| {
            (0..n)
                .map(|_| f64::from(read_pair(rng, s, a, 2.0)))
                .sum::<f64>()
                / n as f64
        };
        let dark = mean(&mut rng, 500.0, 0.0);
        let lit = mean(&mut rng, 500.0, 200.0);
        assert!(
            (dark - 500.0).abs() < 1.0 && (lit - 500.0).abs() < 1.5,
            "{dark} {lit}"
        );
        // 900 counts of signal over 300 of ambient: the on read clips at 1023.
        let clipped = mean(&mut rng, 900.0, 300.0);
        assert!((clipped - 723.0).abs() < 3.0, "{clipped}");
        // Without noise, a signal past the ADC's range reads exactly full scale; with it,
        // the emitter-off read's noise (clipped at 0) only takes off a few counts.
        assert_eq!(read_pair(&mut rng, 5000.0, 0.0, 0.0), ADC_MAX);
        for _ in 0..100 {
            let r = read_pair(&mut rng, 5000.0, 0.0, 2.0);
            assert!((ADC_MAX - 8..=ADC_MAX).contains(&r), "{r}");
        }
    }
}
