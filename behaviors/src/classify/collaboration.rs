//! 002's collaboration of the two schemes (§6.3.1): when the aperture the parametric
//! scheme measured contradicts the size of the class the forest chose, the decision is
//! rejected, the forest retrained without every class of inconsistent size, and the grasp
//! classified again. Retraining happens in [`super::model::Classifier::decide`]; this
//! module only says which classes a measured aperture rules out.

use serde::{Deserialize, Serialize};

/// The widths a class can present between the fingers (m): its narrowest and widest
/// cross-section over the orientations it is grasped in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SizeRange {
    pub min: f64,
    pub max: f64,
}

impl SizeRange {
    /// Whether `aperture` fits the range, `tolerance` either side (soft objects squeeze,
    /// and the estimated kinematics err).
    pub fn admits(&self, aperture: f64, tolerance: f64) -> bool {
        aperture >= self.min - tolerance && aperture <= self.max + tolerance
    }
}

/// The classes whose size rules them out at `aperture`. A class without a size (such as
/// the empty hand) is never ruled out; neither is any class when no aperture was measured.
pub fn inconsistent_classes(
    sizes: &[Option<SizeRange>],
    aperture: Option<f64>,
    tolerance: f64,
) -> Vec<usize> {
    let Some(a) = aperture else { return Vec::new() };
    sizes
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_some_and(|s| !s.admits(a, tolerance)))
        .map(|(c, _)| c)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_aperture_rules_out_the_classes_it_does_not_fit() {
        let sizes = [
            Some(SizeRange {
                min: 0.066,
                max: 0.066,
            }),
            Some(SizeRange {
                min: 0.038,
                max: 0.089,
            }),
            None,
            Some(SizeRange {
                min: 0.102,
                max: 0.102,
            }),
        ];
        assert_eq!(inconsistent_classes(&sizes, Some(0.07), 0.01), vec![3]);
        assert_eq!(inconsistent_classes(&sizes, Some(0.045), 0.01), vec![0, 3]);
        assert!(inconsistent_classes(&sizes, None, 0.01).is_empty());
    }
}
