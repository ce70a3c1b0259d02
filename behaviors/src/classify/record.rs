//! The grasp record (002 §5.1): one open-loop grasp logged at a fixed rate, each sample
//! holding every actuator's target and actual position and every tactile cell's reading.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Why a sample cannot be added to a record.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordError {
    /// A slice has the wrong length.
    Length {
        what: &'static str,
        len: usize,
        expected: usize,
    },
    /// A value is NaN or infinite.
    NotFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Length {
                what,
                len,
                expected,
            } => {
                write!(
                    f,
                    "a sample has {len} {what}, the record expects {expected}"
                )
            }
            Self::NotFinite { what, index, value } => {
                write!(
                    f,
                    "a sample's {what} {index} is {value}, not a finite number"
                )
            }
        }
    }
}

impl std::error::Error for RecordError {}

/// The shape of a record: how many actuators and tactile cells each sample holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordLayout {
    pub actuators: usize,
    pub cells: usize,
}

impl RecordLayout {
    /// Values per sample: targets, actual positions, cell readings.
    fn stride(self) -> usize {
        2 * self.actuators + self.cells
    }
}

/// One grasp: samples every `period` seconds. Actuator positions in radians, cell readings
/// raw (counts) or calibrated (newtons), as the producer says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    pub period: f64,
    pub layout: RecordLayout,
    values: Vec<f64>,
}

impl GraspRecord {
    /// An empty record.
    pub fn new(period: f64, layout: RecordLayout) -> Self {
        Self {
            period,
            layout,
            values: Vec::new(),
        }
    }

    /// Appends a sample, refusing one of the wrong shape or with a non-finite value.
    pub fn push(
        &mut self,
        target: &[f64],
        actual: &[f64],
        cells: &[f64],
    ) -> Result<(), RecordError> {
        let a = self.layout.actuators;
        for (what, slice, expected) in [
            ("targets", target, a),
            ("actual positions", actual, a),
            ("cell readings", cells, self.layout.cells),
        ] {
            if slice.len() != expected {
                return Err(RecordError::Length {
                    what,
                    len: slice.len(),
                    expected,
                });
            }
            if let Some((index, &value)) = slice.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(RecordError::NotFinite { what, index, value });
            }
        }
        self.values.extend_from_slice(target);
        self.values.extend_from_slice(actual);
        self.values.extend_from_slice(cells);
        Ok(())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len() / self.layout.stride()
    }

    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    fn sample(&self, t: usize) -> &[f64] {
        let s = self.layout.stride();
        &self.values[t * s..(t + 1) * s]
    }

    /// Actuator targets at sample `t`.
    pub fn target(&self, t: usize) -> &[f64] {
        &self.sample(t)[..self.layout.actuators]
    }

    /// Actual actuator positions at sample `t`.
    pub fn actual(&self, t: usize) -> &[f64] {
        let a = self.layout.actuators;
        &self.sample(t)[a..2 * a]
    }

    /// Cell readings at sample `t`.
    pub fn cells(&self, t: usize) -> &[f64] {
        &self.sample(t)[2 * self.layout.actuators..]
    }

    /// The record with every cell reading mapped through its cell's calibration.
    pub fn calibrated(&self, calibration: &[CellCalibration]) -> Self {
        assert_eq!(
            calibration.len(),
            self.layout.cells,
            "one calibration per cell"
        );
        let mut out = self.clone();
        let (a2, s) = (2 * self.layout.actuators, self.layout.stride());
        for sample in out.values.chunks_mut(s) {
            for (v, c) in sample[a2..].iter_mut().zip(calibration) {
                *v = c.force(*v);
            }
        }
        out
    }
}

/// A tactile cell's linear calibration: force = (reading − offset) · scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellCalibration {
    /// Reading with nothing touching (counts).
    pub offset: f64,
    /// Newtons per count.
    pub scale: f64,
}

impl CellCalibration {
    /// The force a reading stands for (N).
    pub fn force(&self, reading: f64) -> f64 {
        (reading - self.offset) * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_keep_their_parts_apart_and_bad_ones_are_refused() {
        let mut r = GraspRecord::new(
            0.01,
            RecordLayout {
                actuators: 2,
                cells: 3,
            },
        );
        r.push(&[1.0, 2.0], &[0.5, 1.5], &[10.0, 20.0, 30.0])
            .unwrap();
        r.push(&[1.1, 2.1], &[0.6, 1.6], &[11.0, 21.0, 31.0])
            .unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.target(1), &[1.1, 2.1]);
        assert_eq!(r.actual(0), &[0.5, 1.5]);
        assert_eq!(r.cells(1), &[11.0, 21.0, 31.0]);
        let e = r.push(&[1.0, 2.0], &[0.5], &[0.0; 3]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a sample has 1 actual positions, the record expects 2"
        );
        assert!(matches!(
            r.push(&[1.0, 2.0], &[0.5, 0.5], &[0.0, f64::INFINITY, 0.0]),
            Err(RecordError::NotFinite { index: 1, .. })
        ));
        assert_eq!(r.len(), 2, "a refused sample adds nothing");
        let c = r.calibrated(
            &[CellCalibration {
                offset: 10.0,
                scale: 0.5,
            }; 3],
        );
        assert_eq!(c.cells(0), &[0.0, 5.0, 10.0]);
        assert_eq!(c.actual(0), r.actual(0));
    }
}
