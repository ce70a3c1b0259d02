//! Fingertip optical proximity sensor (000 §III: Vishay TCND5000 emitter/detector pairs,
//! 950 nm, range 2–40 mm, 10-bit ADC, ambient light removed by background subtraction).
//!
//! Response vs distance (000 Fig. 2): rises steeply in the near field, where the emitter and
//! detector cones barely overlap, peaks a few mm out, and falls off roughly as 1/d² in the
//! far field. We model
//!
//! `R(d) = (1 − exp(−(d/d_n)³)) / (d + d_0)²`, normalised to a peak of 1,
//!
//! and the reading `o = ρ · PEAK_COUNTS · R(d + inset) · cos φ + noise`, quantised to 10 bits,
//! where ρ is the surface's IR reflectivity relative to the reference surface (000 scales a
//! single reference model by the object's peak value), φ the incidence angle (a Lambertian
//! surface returns ∝ cos φ) and `inset` the depth of the sensor behind the pad (000: the
//! sensors are inset so that the useful range is the far field). The detector sees a cone,
//! modelled as a centre ray and four rays at `CONE_HALF_ANGLE`. Crosstalk between pairs is
//! ignored, as in 000. Background subtraction cancels ambient light exactly; what remains is
//! the Gaussian noise of the two ADC reads.

use std::sync::OnceLock;

/// Near-field scale d_n [m]: where the cones begin to overlap.
pub const NEAR_FIELD_SCALE: f64 = 0.003;
/// Far-field offset d_0 [m] of the 1/(d + d_0)² falloff.
pub const FAR_FIELD_OFFSET: f64 = 0.001;
/// Reading at the response peak for the reference surface (ρ = 1) at normal incidence,
/// leaving head-room under the 10-bit ceiling.
pub const PEAK_COUNTS: f64 = 950.0;
/// 10-bit ADC full scale.
pub const ADC_MAX: u16 = 1023;
/// Sensor inset behind the finger pad [m] (000: inset so touching is already far field).
pub const INSET: f64 = 0.004;
/// Largest distance worth casting for [m] (TCND5000 range 2–40 mm, plus margin).
pub const MAX_RANGE: f64 = 0.06;
/// Half angle of the detector cone [rad].
pub const CONE_HALF_ANGLE: f64 = 0.14;
/// Default noise, standard deviation in counts (two ADC reads).
pub const DEFAULT_NOISE_COUNTS: f64 = 2.0;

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

/// Noise-free reading in counts for a surface at `distance` from the pad (the sensor sits
/// `INSET` behind it), reflectivity ρ, incidence angle φ [rad].
pub fn expected_counts(distance_from_pad: f64, reflectivity: f64, incidence: f64) -> f64 {
    let c = incidence.cos().max(0.0);
    reflectivity.max(0.0) * PEAK_COUNTS * response(distance_from_pad + INSET) * c
}

/// Quantise a background-subtracted value to the 10-bit ADC range.
pub fn quantise(counts: f64) -> u16 {
    if !counts.is_finite() {
        return 0;
    }
    counts.round().clamp(0.0, ADC_MAX as f64) as u16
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn response_rises_in_the_near_field_and_peaks_a_few_mm_out() {
        let dp = peak_distance();
        assert!(dp > 0.002 && dp < 0.008, "peak at {dp} m");
        assert!(response(0.0005) < 0.2 * response(dp));
        assert!(response(dp * 0.5) < response(dp));
        assert!((response(dp) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn far_field_falls_off_as_inverse_square() {
        // Between 20 and 40 mm the ratio is close to (20+1)²/(40+1)² ≈ 0.26.
        let ratio = response(0.040) / response(0.020);
        let expected = ((0.020 + FAR_FIELD_OFFSET) / (0.040 + FAR_FIELD_OFFSET)).powi(2);
        assert!((ratio - expected).abs() < 0.01, "{ratio} vs {expected}");
    }

    #[test]
    fn reading_scales_with_reflectivity_and_incidence() {
        let a = expected_counts(0.01, 1.0, 0.0);
        assert!((expected_counts(0.01, 0.5, 0.0) - a / 2.0).abs() < 1e-9);
        assert!((expected_counts(0.01, 1.0, 1.0) - a * 1.0f64.cos()).abs() < 1e-9);
        assert_eq!(expected_counts(0.01, 0.0, 0.0), 0.0);
        // Touching the pad reads less than the far field just after the peak would
        // suggest only if the inset puts the pad inside the near field; with our inset
        // the pad is already past the peak: monotone over the useful range.
        assert!(expected_counts(0.0, 1.0, 0.0) > expected_counts(0.005, 1.0, 0.0));
    }

    #[test]
    fn readings_are_ten_bit() {
        assert_eq!(quantise(5000.0), 1023);
        assert_eq!(quantise(-3.0), 0);
        assert_eq!(quantise(f64::NAN), 0);
        assert_eq!(quantise(12.4), 12);
    }
}
