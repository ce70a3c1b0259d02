//! The calibration as the leaves use it, precomputed once, and when a finger's belief may
//! start.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use crate::pretouch::calibration::{CalibrationSet, Readings, Reflectivity};
use crate::pretouch::finger_distance::ParallelProfile;
use crate::pretouch::{ForwardModel, ForwardTable, PoseGrid};

/// A calibration, with everything precomputed from it that the leaves need.
pub struct ProximityModel {
    pub model: ForwardModel,
    pub table: ForwardTable,
    pub profile: ParallelProfile,
    pub reference: Reflectivity,
    pub grid: PoseGrid,
}

impl ProximityModel {
    /// The model for a calibration set, tabulated for the default belief grid.
    pub fn new(set: &CalibrationSet) -> Self {
        let model = ForwardModel::new(set);
        let grid = PoseGrid::default_belief();
        let table = model.tabulate(model.table_grid_for(&grid));
        Self {
            profile: ParallelProfile::from_model(&model),
            reference: Reflectivity::of_reference(set),
            model,
            table,
            grid,
        }
    }

    /// The model of the calibration file at `path`, loaded and tabulated once per process.
    pub fn load(path: &Path) -> Result<Arc<ProximityModel>, String> {
        static CACHE: OnceLock<Mutex<Vec<(PathBuf, Arc<ProximityModel>)>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        let mut cached = cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, m)) = cached.iter().find(|(p, _)| *p == key) {
            return Ok(m.clone());
        }
        let set = CalibrationSet::load(path).map_err(|e| e.to_string())?;
        let m = Arc::new(ProximityModel::new(&set));
        cached.push((key, m.clone()));
        Ok(m)
    }
}

/// When a finger's belief may start: once its readings put the surface well inside the
/// belief grid's distances, for a few readings in a row. The belief lives in the pad frame
/// of its first observation; a surface beyond the grid there (a first return that is only
/// noise, or a dim far field) could never be represented, and "nothing seen" would pull the
/// belief to the grid's far end.
#[derive(Debug, Clone, Copy, Default)]
pub struct StartGate {
    in_a_row: u32,
}

impl StartGate {
    /// Readings in a row that must agree.
    pub const READINGS: u32 = 3;
    /// The apparent distance (a parallel surface giving the brightest reading) must be
    /// under this fraction of the grid's largest distance.
    pub const GRID_FRACTION: f64 = 0.8;

    /// Takes one reading; `true` once the belief may start (and from then on).
    pub fn admit(&mut self, model: &ProximityModel, refl: &Reflectivity, raw: &Readings) -> bool {
        if self.in_a_row >= Self::READINGS {
            return true;
        }
        let near = model
            .profile
            .nearest_apparent_distance(&refl.normalise(raw))
            .is_some_and(|d| d < Self::GRID_FRACTION * model.grid.d.max);
        self.in_a_row = if near { self.in_a_row + 1 } else { 0 };
        self.in_a_row >= Self::READINGS
    }

    /// Whether the belief has started.
    pub fn open(&self) -> bool {
        self.in_a_row >= Self::READINGS
    }
}
