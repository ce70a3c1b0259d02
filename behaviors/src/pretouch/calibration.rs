//! The calibration set and the object's reflectivity (000 §III-A).
//!
//! "As opposed to fully characterizing every surface with a separate model, we use a single
//! reference model that is scaled with an estimate of the object's IR reflectivity
//! parameter." 000 recorded 1904 readings o = (o₁, o₂, o₃) of a Kodak grey card at known
//! poses (d 0.5–3.4 cm, x_rot −30..110°, z_rot −40..140°) and scaled them to 1..100.
//!
//! Here a calibration set is the raw (background-subtracted) readings of sensors 1–3 at every
//! node of a [`PoseGrid`] of reference-surface poses, in the pad frame (`surface_pose`). It is
//! saved as RON; errors loading one name the line and column. Readings stay raw in the file;
//! [`Reflectivity`] maps raw readings of any object to 000's 1..100 scale, on which the
//! forward model (`lwlr`) and the noise model (`belief`) work.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::pose_grid::PoseGrid;
use super::surface_pose::SurfacePose;

/// Number of sensors in the constellation the pose model uses (000 §III: sensors 1–3 in a
/// triangle; sensor 4, tilted 45°, "is not included in this sensor model because it rarely
/// focuses on the same flat surface as the other three").
pub const CONSTELLATION_SENSORS: usize = 3;

/// Readings of the constellation's three sensors.
pub type Readings = [f64; CONSTELLATION_SENSORS];

/// Bottom of 000's normalised reading scale ("sensor readings were scaled to vary from 1 to
/// 100", §IV-D): no return.
pub const NORMALISED_FLOOR: f64 = 1.0;
/// Top of 000's normalised reading scale: the surface's peak reading.
pub const NORMALISED_PEAK: f64 = 100.0;

/// Readings of a reference surface at every node of a grid of known surface poses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSet {
    /// Where the data came from (rig, sensor, reference surface, date).
    pub description: String,
    /// The surface poses visited (pad frame; metres and radians).
    pub grid: PoseGrid,
    /// Raw readings of sensors 1–3 at each node, in [`PoseGrid`] order (d fastest).
    pub readings: Vec<Readings>,
}

/// Why a calibration set could not be read, written or used.
#[derive(Debug)]
pub enum CalibrationError {
    /// The file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        message: String,
    },
    /// The text is not a calibration set.
    Parse {
        /// The file (or `<text>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong there.
        message: String,
    },
    /// The set parses but cannot be used.
    Invalid {
        /// The file (or `<text>`).
        file: String,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, message } => write!(f, "{}: {message}", path.display()),
            Self::Parse {
                file,
                line,
                col,
                message,
            } => write!(f, "{file}:{line}:{col}: {message}"),
            Self::Invalid { file, message } => {
                write!(f, "{file}: invalid calibration set: {message}")
            }
        }
    }
}

impl std::error::Error for CalibrationError {}

impl CalibrationSet {
    /// Record a calibration set by asking `read` for the readings at every grid pose, in
    /// grid order: the loop a calibration rig's tree runs (move the reference surface, settle,
    /// average, record), or a sensor model's closed form.
    pub fn record(
        description: impl Into<String>,
        grid: PoseGrid,
        mut read: impl FnMut(&SurfacePose) -> Readings,
    ) -> Result<Self, CalibrationError> {
        grid.validate()
            .map_err(|message| CalibrationError::Invalid {
                file: "<recorded>".into(),
                message,
            })?;
        let readings = (0..grid.len()).map(|n| read(&grid.pose_at(n))).collect();
        let set = Self {
            description: description.into(),
            grid,
            readings,
        };
        set.validate("<recorded>")?;
        Ok(set)
    }

    /// Parse a set from RON text; `file` names it in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self, CalibrationError> {
        let set: Self = ron::from_str(text).map_err(|e| CalibrationError::Parse {
            file: file.to_string(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
        set.validate(file)?;
        Ok(set)
    }

    /// Load a set from a RON file.
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let text = std::fs::read_to_string(path).map_err(|e| CalibrationError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_ron(&text, &path.display().to_string())
    }

    /// The set as RON text: one node's readings per line, each preceded by nothing but its
    /// position in grid order (d fastest), so that the file stays diffable.
    pub fn to_ron(&self) -> Result<String, CalibrationError> {
        let config = ron::ser::PrettyConfig::new()
            .depth_limit(3)
            .separate_tuple_members(false)
            .struct_names(false);
        ron::ser::to_string_pretty(self, config).map_err(|e| CalibrationError::Invalid {
            file: "<memory>".into(),
            message: e.to_string(),
        })
    }

    /// Save the set as a RON file, after a comment header (`header` lines, each prefixed
    /// with `// `) saying how to regenerate it.
    pub fn save(&self, path: &Path, header: &str) -> Result<(), CalibrationError> {
        self.validate(&path.display().to_string())?;
        let mut text = String::new();
        for line in header.lines() {
            text.push_str("// ");
            text.push_str(line);
            text.push('\n');
        }
        text.push_str(&self.to_ron()?);
        text.push('\n');
        std::fs::write(path, text).map_err(|e| CalibrationError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Why the set cannot be used, if it cannot.
    pub fn validate(&self, file: &str) -> Result<(), CalibrationError> {
        let invalid = |message: String| CalibrationError::Invalid {
            file: file.to_string(),
            message,
        };
        self.grid.validate().map_err(&invalid)?;
        if self.readings.len() != self.grid.len() {
            return Err(invalid(format!(
                "the grid has {} × {} × {} = {} poses but there are {} readings",
                self.grid.d.count,
                self.grid.x_rot.count,
                self.grid.z_rot.count,
                self.grid.len(),
                self.readings.len()
            )));
        }
        if let Some((n, r)) = self
            .readings
            .iter()
            .enumerate()
            .find(|(_, r)| r.iter().any(|v| !v.is_finite() || *v < 0.0))
        {
            let (i, j, k) = self.grid.node(n);
            return Err(invalid(format!(
                "reading {n} (d #{i}, x_rot #{j}, z_rot #{k}) is {r:?}: readings must be \
                 finite and not negative"
            )));
        }
        let peak = self.peak();
        if peak.is_nan() || peak <= 0.0 {
            return Err(invalid(
                "the reference surface reads nothing parallel to the pad at the nearest \
                 distance: it has no peak to scale objects by"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The reference surface's peak reading: the largest of sensors 1–3 with the surface
    /// parallel to the pad (x_rot = z_rot = 0, bilinear between the calibrated orientations
    /// around it) at the nearest calibrated distance. 000 §V-B: "the peak sensor value is
    /// only seen when the finger is parallel to the object surface"; defining the reference's
    /// peak at the same pose makes it comparable with an object's peak seen on touching it.
    pub fn peak(&self) -> f64 {
        let g = &self.grid;
        let (j, fx) = g.x_rot.locate(0.0);
        let (k, fz) = g.z_rot.locate(0.0);
        let mut r = [0.0; CONSTELLATION_SENSORS];
        for (dj, wx) in [(0, 1.0 - fx), (1, fx)] {
            for (dk, wz) in [(0, 1.0 - fz), (1, fz)] {
                let v = self.readings.get(g.index(0, j + dj, k + dk));
                for (s, o) in r.iter_mut().enumerate() {
                    *o += wx * wz * v.map_or(0.0, |v| v[s]);
                }
            }
        }
        r.into_iter().fold(0.0, f64::max)
    }

    /// Readings at node (i, j, k).
    pub fn at(&self, i: usize, j: usize, k: usize) -> &Readings {
        &self.readings[self.grid.index(i, j, k)]
    }
}

/// Records a calibration set one pose at a time, for a rig driven by a tree: ask for the
/// next pose, move the reference surface there, settle, average the readings, record them;
/// repeat until there is no next pose, then finish. Poses come in grid order (d fastest), so
/// the rig sweeps distance at each orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRecorder {
    description: String,
    grid: PoseGrid,
    readings: Vec<Readings>,
}

impl CalibrationRecorder {
    /// A recorder for `grid`.
    pub fn new(description: impl Into<String>, grid: PoseGrid) -> Result<Self, CalibrationError> {
        grid.validate()
            .map_err(|message| CalibrationError::Invalid {
                file: "<recorder>".into(),
                message,
            })?;
        Ok(Self {
            description: description.into(),
            grid,
            readings: Vec::with_capacity(grid.len()),
        })
    }

    /// The pose to record next, `None` when every pose has been recorded.
    pub fn next_pose(&self) -> Option<SurfacePose> {
        (self.readings.len() < self.grid.len()).then(|| self.grid.pose_at(self.readings.len()))
    }

    /// Poses recorded so far, and in all.
    pub fn progress(&self) -> (usize, usize) {
        (self.readings.len(), self.grid.len())
    }

    /// Record the readings at the pose [`Self::next_pose`] returned.
    pub fn record(&mut self, readings: Readings) -> Result<(), CalibrationError> {
        let invalid = |message: String| CalibrationError::Invalid {
            file: "<recorder>".into(),
            message,
        };
        if self.next_pose().is_none() {
            return Err(invalid(format!(
                "all {} poses are already recorded",
                self.grid.len()
            )));
        }
        if readings.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(invalid(format!(
                "readings {readings:?} at pose #{} must be finite and not negative",
                self.readings.len()
            )));
        }
        self.readings.push(readings);
        Ok(())
    }

    /// The calibration set, once every pose is recorded.
    pub fn finish(self) -> Result<CalibrationSet, CalibrationError> {
        if let Some(pose) = self.next_pose() {
            return Err(CalibrationError::Invalid {
                file: "<recorder>".into(),
                message: format!(
                    "only {} of {} poses recorded (next: {pose:?})",
                    self.readings.len(),
                    self.grid.len()
                ),
            });
        }
        let set = CalibrationSet {
            description: self.description,
            grid: self.grid,
            readings: self.readings,
        };
        set.validate("<recorder>")?;
        Ok(set)
    }
}

/// An object's IR reflectivity, as its peak reading in raw counts (000 §III-A: "a single
/// reference model scaled by the object's peak value"; "by scaling with the estimated peak
/// value, the model becomes roughly invariant to surface brightness").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reflectivity {
    /// The object's peak reading (counts).
    pub peak: f64,
}

impl Reflectivity {
    /// A reflectivity from a peak reading; `None` unless it is finite and positive.
    pub fn from_peak(peak: f64) -> Option<Self> {
        (peak.is_finite() && peak > 0.0).then_some(Self { peak })
    }

    /// The reference surface's own reflectivity: its calibration peak.
    pub fn of_reference(set: &CalibrationSet) -> Self {
        Self { peak: set.peak() }
    }

    /// Brightness relative to the reference surface (1 for the reference itself).
    pub fn relative_to(&self, reference: &Reflectivity) -> f64 {
        self.peak / reference.peak
    }

    /// Raw readings on 000's 1..100 scale for this object: 0 → 1, the peak → 100, linearly.
    /// Not clamped: a reading above the estimated peak maps above 100.
    pub fn normalise(&self, raw: &Readings) -> Readings {
        raw.map(|o| self.normalise_one(o))
    }

    /// One raw reading on the 1..100 scale.
    pub fn normalise_one(&self, raw: f64) -> f64 {
        NORMALISED_FLOOR + (NORMALISED_PEAK - NORMALISED_FLOOR) * raw / self.peak
    }

    /// Model readings on the 1..100 scale back to this object's raw counts: the reference
    /// model scaled by the object's peak value.
    pub fn denormalise(&self, normalised: &Readings) -> Readings {
        normalised
            .map(|o| (o - NORMALISED_FLOOR) / (NORMALISED_PEAK - NORMALISED_FLOOR) * self.peak)
    }
}

/// Estimates a new object's reflectivity as the peak reading seen while a finger closes on
/// it (000 §III-A, footnote 3: "a single grasp of the object, particularly with the use of
/// raw values to attempt to align at least one finger with the surface of the object, is
/// sufficient to collect the required value").
///
/// Tracks the largest reading of sensors 1–3 over all fingers and cycles, ignoring readings
/// below `detection_floor` (no return). Allocation-free; feed it every reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakEstimator {
    /// Raw readings at or below this are treated as no return (counts).
    pub detection_floor: f64,
    peak: f64,
    samples: usize,
}

/// Why no reflectivity could be estimated.
#[derive(Debug, Clone, PartialEq)]
pub enum ReflectivityError {
    /// No reading rose above the detection floor: the object returned no light (000 §V-C:
    /// the failures on a shiny aluminium can and a transparent cup).
    NoReturn {
        /// The floor (counts).
        detection_floor: f64,
        /// Readings observed.
        readings: usize,
    },
}

impl fmt::Display for ReflectivityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoReturn {
                detection_floor,
                readings,
            } => write!(
                f,
                "no optical return: none of {readings} proximity readings rose above \
                 {detection_floor} counts (transparent or mirror-like surface, or nothing \
                 within range)"
            ),
        }
    }
}

impl std::error::Error for ReflectivityError {}

impl PeakEstimator {
    /// An estimator that ignores readings at or below `detection_floor` counts.
    pub fn new(detection_floor: f64) -> Self {
        Self {
            detection_floor: if detection_floor.is_finite() {
                detection_floor.max(0.0)
            } else {
                0.0
            },
            peak: 0.0,
            samples: 0,
        }
    }

    /// Take one cycle's raw readings of one finger's sensors 1–3. Non-finite readings are
    /// ignored.
    pub fn observe(&mut self, raw: &Readings) {
        for &o in raw {
            self.samples += 1;
            if o.is_finite() && o > self.detection_floor && o > self.peak {
                self.peak = o;
            }
        }
    }

    /// Readings taken so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The object's reflectivity, or why there is none.
    pub fn estimate(&self) -> Result<Reflectivity, ReflectivityError> {
        Reflectivity::from_peak(self.peak).ok_or(ReflectivityError::NoReturn {
            detection_floor: self.detection_floor,
            readings: self.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pretouch::pose_grid::Axis;

    fn small_grid() -> PoseGrid {
        PoseGrid::new(
            Axis::new(0.0, 0.01, 3).unwrap(),
            Axis::new(-0.5, 0.5, 2).unwrap(),
            Axis::new(-0.5, 0.5, 2).unwrap(),
        )
        .unwrap()
    }

    fn small_set() -> CalibrationSet {
        // Readings that encode their pose, so a mix-up of the order would show.
        CalibrationSet::record("test", small_grid(), |s| {
            [
                100.0 - 1000.0 * s.d,
                50.0 + 10.0 * s.x_rot,
                50.0 + 10.0 * s.z_rot,
            ]
        })
        .unwrap()
    }

    #[test]
    fn recorded_readings_follow_grid_order_with_distance_fastest() {
        let set = small_set();
        assert_eq!(set.readings.len(), 12);
        // Node (d #2, x #1, z #0): d = 0.01, x = 0.5, z = −0.5.
        assert_eq!(set.at(2, 1, 0), &[90.0, 55.0, 45.0]);
        assert_eq!(set.readings[1], [95.0, 45.0, 45.0]);
        // Parallel (x = z = 0, midway between the ±0.5 rad nodes) at d = 0:
        // (100, 50 + 10·0, 50 + 10·0) → the peak is 100.
        assert!((set.peak() - 100.0).abs() < 1e-12);
    }

    #[test]
    fn a_recorder_visits_the_grid_in_order_and_matches_record() {
        let mut r = CalibrationRecorder::new("test", small_grid()).unwrap();
        let reading = |s: &SurfacePose| {
            [
                100.0 - 1000.0 * s.d,
                50.0 + 10.0 * s.x_rot,
                50.0 + 10.0 * s.z_rot,
            ]
        };
        assert!(r.record([f64::NAN, 0.0, 0.0]).is_err());
        while let Some(pose) = r.next_pose() {
            r.record(reading(&pose)).unwrap();
        }
        assert_eq!(r.progress(), (12, 12));
        assert!(
            r.record([1.0; 3])
                .unwrap_err()
                .to_string()
                .contains("already")
        );
        assert_eq!(r.finish().unwrap(), small_set());
        let mut early = CalibrationRecorder::new("test", small_grid()).unwrap();
        early.record([1.0; 3]).unwrap();
        let e = early.finish().unwrap_err().to_string();
        assert!(e.contains("only 1 of 12"), "{e}");
    }

    #[test]
    fn ron_round_trip_preserves_the_set() {
        let set = small_set();
        let text = set.to_ron().unwrap();
        let back = CalibrationSet::from_ron(&text, "x.ron").unwrap();
        assert_eq!(back, set);
    }

    #[test]
    fn save_writes_a_header_and_load_reads_it_back() {
        let dir = std::env::temp_dir().join(format!("tendon-calib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("set.ron");
        let set = small_set();
        set.save(&path, "made by a test\nsecond line").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("// made by a test\n// second line\n"));
        assert_eq!(CalibrationSet::load(&path).unwrap(), set);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_syntax_error_is_located_by_line_and_column() {
        let text = "(\n  description: \"x\",\n  grid: oops,\n)";
        let e = CalibrationSet::from_ron(text, "bad.ron").unwrap_err();
        match &e {
            CalibrationError::Parse { line, col, .. } => {
                assert_eq!(*line, 3);
                assert!(*col >= 9, "col {col}");
            }
            other => panic!("expected a parse error, got {other}"),
        }
        assert!(e.to_string().starts_with("bad.ron:3:"), "{e}");
    }

    #[test]
    fn an_unknown_field_is_refused_where_it_is() {
        let text = "(\n  description: \"x\",\n  colour: 3,\n)";
        let e = CalibrationSet::from_ron(text, "bad.ron").unwrap_err();
        assert!(matches!(e, CalibrationError::Parse { line: 3, .. }), "{e}");
    }

    #[test]
    fn a_reading_count_that_does_not_match_the_grid_is_refused() {
        let mut set = small_set();
        set.readings.pop();
        let text = set.to_ron().unwrap();
        let e = CalibrationSet::from_ron(&text, "short.ron").unwrap_err();
        assert!(
            e.to_string().contains("12 poses but there are 11 readings"),
            "{e}"
        );
    }

    #[test]
    fn negative_or_all_zero_readings_are_refused() {
        let mut set = small_set();
        set.readings[4][1] = -2.0;
        let e = CalibrationSet::from_ron(&set.to_ron().unwrap(), "neg.ron").unwrap_err();
        assert!(e.to_string().contains("reading 4"), "{e}");
        let zero = CalibrationSet::record("z", small_grid(), |_| [0.0; 3]).unwrap_err();
        assert!(zero.to_string().contains("no peak"), "{zero}");
    }

    #[test]
    fn a_bad_grid_in_a_file_is_refused_with_the_axis_named() {
        let mut set = small_set();
        set.grid.x_rot.max = set.grid.x_rot.min;
        let e = CalibrationSet::from_ron(&set.to_ron().unwrap(), "g.ron").unwrap_err();
        assert!(e.to_string().contains("x_rot axis"), "{e}");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = CalibrationSet::load(Path::new("/nonexistent/calib.ron")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/calib.ron:"), "{e}");
    }

    #[test]
    fn normalising_maps_zero_to_one_and_the_peak_to_one_hundred() {
        let r = Reflectivity::from_peak(400.0).unwrap();
        let n = r.normalise(&[0.0, 400.0, 200.0]);
        // 1 + 99 · 200/400 = 50.5
        assert_eq!(n, [1.0, 100.0, 50.5]);
        let back = r.denormalise(&n);
        assert!((back[2] - 200.0).abs() < 1e-12);
        assert!(Reflectivity::from_peak(0.0).is_none());
        assert!(Reflectivity::from_peak(f64::NAN).is_none());
    }

    #[test]
    fn a_darker_object_scales_the_reference_model_down() {
        let reference = Reflectivity::from_peak(800.0).unwrap();
        let dark = Reflectivity::from_peak(200.0).unwrap();
        assert_eq!(dark.relative_to(&reference), 0.25);
        // The reference model predicts 50.5 (half its peak); the dark object then reads
        // half of *its* peak, 100 counts.
        assert!((dark.denormalise(&[50.5; 3])[0] - 100.0).abs() < 1e-12);
    }

    #[test]
    fn peak_estimator_keeps_the_largest_reading_above_the_floor() {
        let mut p = PeakEstimator::new(5.0);
        assert!(matches!(
            p.estimate(),
            Err(ReflectivityError::NoReturn { readings: 0, .. })
        ));
        p.observe(&[3.0, 4.0, 2.0]);
        assert!(p.estimate().is_err(), "below the floor is no return");
        p.observe(&[120.0, f64::NAN, 80.0]);
        p.observe(&[90.0, 300.0, 10.0]);
        p.observe(&[f64::INFINITY, 0.0, 0.0]);
        assert_eq!(p.estimate().unwrap().peak, 300.0);
        assert_eq!(p.samples(), 12);
        let e = PeakEstimator::new(5.0).estimate().unwrap_err().to_string();
        assert!(e.contains("no optical return"), "{e}");
    }
}
