//! The classifier model file: a trained forest with what it needs to be used safely and to
//! retrain for 002's collaboration step: the feature layout it was trained on, the classes
//! (names, sizes, round cross-sections), the forest settings and the training rows.
//!
//! RON, versioned by [`FORMAT`]: a file of another format, or trained on another feature
//! layout than the hand records, is refused with an error that says which.

use std::borrow::Cow;
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::collaboration::{SizeRange, inconsistent_classes};
use super::dataset::{Dataset, DatasetError};
use super::features::FeatureLayout;
use super::forest::{Forest, ForestConfig};

/// The model-file format this build reads and writes.
pub const FORMAT: u32 = 1;

/// What the model knows of a class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassInfo {
    pub name: String,
    /// The widths the object presents between the fingers; `None` for the empty hand.
    pub size: Option<SizeRange>,
    /// The diameter of a round object's cross-section, for its pose in hand (m).
    pub round: Option<f64>,
}

/// Why a model cannot be read or used.
#[derive(Debug)]
pub enum ModelError {
    Io {
        file: String,
        error: std::io::Error,
    },
    /// Not RON of this shape: file, line and column.
    Parse {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// Another format version.
    Format {
        file: String,
        found: u32,
    },
    /// Trained on another feature layout than the hand records.
    Layout {
        trained: FeatureLayout,
        recorded: FeatureLayout,
    },
    /// A row to classify has the wrong number of features.
    Row {
        len: usize,
        expected: usize,
    },
    /// The file's parts do not fit together.
    Invalid {
        file: String,
        message: String,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { file, error } => write!(f, "{file}: {error}"),
            Self::Parse {
                file,
                line,
                column,
                message,
            } => write!(f, "{file}:{line}:{column}: {message}"),
            Self::Format { file, found } => write!(
                f,
                "{file}: model format {found}, but this tendon reads format {FORMAT}; \
                 retrain it with `tendon train classify`"
            ),
            Self::Layout { trained, recorded } => write!(
                f,
                "the model was trained on {} actuators and {} cells, but the hand records {} \
                 actuators and {} cells",
                trained.record.actuators,
                trained.record.cells,
                recorded.record.actuators,
                recorded.record.cells
            ),
            Self::Invalid { file, message } => write!(f, "{file}: {message}"),
            Self::Row { len, expected } => {
                write!(
                    f,
                    "a grasp of {len} features, but the model takes {expected}"
                )
            }
        }
    }
}

impl std::error::Error for ModelError {}

/// The training rows, kept so that the collaboration step can retrain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingRows {
    pub rows: Vec<Vec<f64>>,
    pub labels: Vec<usize>,
}

/// A trained classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifierModel {
    pub format: u32,
    pub layout: FeatureLayout,
    pub classes: Vec<ClassInfo>,
    pub config: ForestConfig,
    /// Largest disagreement between an aperture and a class's size that still admits the
    /// class (m).
    pub size_tolerance: f64,
    pub training: TrainingRows,
    pub forest: Forest,
}

/// A model ready to classify at grasp time: besides the model's forest, one forest for
/// every set of classes some aperture can rule out, grown when the classifier is built.
/// An aperture only ever rules out the classes whose size interval it lies outside, so as
/// it varies the set changes only at the intervals' ends: at most 2·classes + 1 sets. With
/// those forests ready, 002's "retrain and reclassify" costs one classification; the
/// forests are the ones retraining would grow (same rows, same seed), so every decision is
/// the same as [`ClassifierModel::decide_by_retraining`]'s.
#[derive(Debug, Clone)]
pub struct Classifier {
    pub model: ClassifierModel,
    /// Each reachable non-empty set of ruled-out classes, and the forest grown without them
    /// (`None` when that leaves no rows).
    without: Vec<(Vec<usize>, Option<Forest>)>,
}

impl Classifier {
    /// Grows the forests of every set of classes an aperture can rule out.
    pub fn new(model: ClassifierModel) -> Self {
        let tol = model.size_tolerance;
        let mut ends: Vec<f64> = model
            .classes
            .iter()
            .filter_map(|c| c.size)
            .flat_map(|s| [s.min - tol, s.max + tol])
            .collect();
        ends.sort_by(f64::total_cmp);
        // An aperture at each end, between each two, and beyond the outermost reaches every
        // set (an interval admits its own ends).
        let mut probes: Vec<f64> = ends.clone();
        probes.extend(ends.windows(2).map(|w| (w[0] + w[1]) / 2.0));
        if let (Some(&lo), Some(&hi)) = (ends.first(), ends.last()) {
            probes.extend([lo - 1.0, hi + 1.0]);
        }
        let mut without: Vec<(Vec<usize>, Option<Forest>)> = Vec::new();
        for a in probes {
            let set = model.ruled_out(Some(a));
            if !set.is_empty() && !without.iter().any(|(s, _)| *s == set) {
                let forest = model.forest_without(&set);
                without.push((set, forest));
            }
        }
        Self { model, without }
    }

    /// How many forests were grown in advance.
    pub fn prepared(&self) -> usize {
        self.without.len()
    }

    /// Classifies `row`; if `aperture` rules out the chosen class, classifies again by the
    /// forest grown without every class it rules out (002 §6.3.1).
    pub fn decide(&self, row: &[f64], aperture: Option<f64>) -> Result<Decision, ModelError> {
        self.model.decide_with(row, aperture, |excluded| {
            self.without
                .iter()
                .find(|(s, _)| s == excluded)
                .and_then(|(_, f)| f.as_ref())
                .map(Cow::Borrowed)
        })
    }
}

/// One classification.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    pub class: usize,
    /// The class's share of the votes.
    pub probability: f64,
    /// The forest's first choice, when the aperture contradicted it and the forest was
    /// retrained without the classes of inconsistent size.
    pub rejected: Option<usize>,
}

impl ClassifierModel {
    /// Trains a forest on `rows`; `classes[label]` describes each label.
    pub fn train(
        layout: FeatureLayout,
        classes: Vec<ClassInfo>,
        config: ForestConfig,
        size_tolerance: f64,
        rows: Vec<Vec<f64>>,
        labels: Vec<usize>,
    ) -> Result<Self, DatasetError> {
        let data = Dataset::new(&rows, &labels, classes.len())?;
        if data.features() != layout.len() {
            return Err(DatasetError::RowLength {
                row: 0,
                len: data.features(),
                expected: layout.len(),
            });
        }
        let forest = Forest::train(&data, &config).forest;
        Ok(Self {
            format: FORMAT,
            layout,
            classes,
            config,
            size_tolerance,
            training: TrainingRows { rows, labels },
            forest,
        })
    }

    /// The training rows as a dataset.
    pub fn dataset(&self) -> Dataset {
        Dataset::new(
            &self.training.rows,
            &self.training.labels,
            self.classes.len(),
        )
        .expect("checked when the model was built or read")
    }

    /// Classifies `row`; if `aperture` rules out the chosen class, retrains without every
    /// class it rules out and classifies again (002 §6.3.1). This is the paper's procedure,
    /// kept as the reference [`Classifier::decide`] must agree with; a grasp-time caller
    /// uses [`Classifier`], which grew those forests in advance.
    pub fn decide_by_retraining(
        &self,
        row: &[f64],
        aperture: Option<f64>,
    ) -> Result<Decision, ModelError> {
        self.decide_with(row, aperture, |excluded| {
            self.forest_without(excluded).map(Cow::Owned)
        })
    }

    /// The collaboration step with the forest `without` gives for a set of ruled-out
    /// classes (`None`: every class with rows is ruled out, and the first choice stands,
    /// flagged).
    fn decide_with<'a>(
        &self,
        row: &[f64],
        aperture: Option<f64>,
        without: impl FnOnce(&[usize]) -> Option<Cow<'a, Forest>>,
    ) -> Result<Decision, ModelError> {
        if row.len() != self.layout.len() {
            return Err(ModelError::Row {
                len: row.len(),
                expected: self.layout.len(),
            });
        }
        let (class, probability) = self.forest.predict(row);
        let excluded = self.ruled_out(aperture);
        if !excluded.contains(&class) {
            return Ok(Decision {
                class,
                probability,
                rejected: None,
            });
        }
        Ok(match without(&excluded) {
            Some(forest) => {
                let (second, p) = forest.predict(row);
                Decision {
                    class: second,
                    probability: p,
                    rejected: Some(class),
                }
            }
            None => Decision {
                class,
                probability,
                rejected: Some(class),
            },
        })
    }

    /// The classes `aperture` rules out.
    fn ruled_out(&self, aperture: Option<f64>) -> Vec<usize> {
        let sizes: Vec<Option<SizeRange>> = self.classes.iter().map(|c| c.size).collect();
        inconsistent_classes(&sizes, aperture, self.size_tolerance)
    }

    /// The forest retrained without the classes `excluded` (`None` if no row is left).
    fn forest_without(&self, excluded: &[usize]) -> Option<Forest> {
        let data = self.dataset().without_classes(excluded);
        (!data.is_empty()).then(|| Forest::train(&data, &self.config).forest)
    }

    /// Refuses to run on a hand whose records have another layout.
    pub fn check_layout(&self, recorded: FeatureLayout) -> Result<(), ModelError> {
        if self.layout == recorded {
            Ok(())
        } else {
            Err(ModelError::Layout {
                trained: self.layout,
                recorded,
            })
        }
    }

    /// The model as RON text.
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default().depth_limit(4))
            .expect("a model always serialises")
    }

    /// Reads a model from RON `text`; `file` names it in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self, ModelError> {
        let model: Self = ron::from_str(text).map_err(|e| ModelError::Parse {
            file: file.into(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let invalid = |message: String| ModelError::Invalid {
            file: file.into(),
            message,
        };
        if model.format != FORMAT {
            return Err(ModelError::Format {
                file: file.into(),
                found: model.format,
            });
        }
        let data = Dataset::new(
            &model.training.rows,
            &model.training.labels,
            model.classes.len(),
        )
        .map_err(|e| invalid(format!("training rows: {e}")))?;
        if data.features() != model.layout.len() {
            return Err(invalid(format!(
                "training rows have {} features, the layout {}",
                data.features(),
                model.layout.len()
            )));
        }
        if model.forest.features() != model.layout.len()
            || model.forest.classes() != model.classes.len()
        {
            return Err(invalid(
                "the forest does not match the layout and classes".into(),
            ));
        }
        model
            .forest
            .check()
            .map_err(|e| invalid(format!("forest: {e}")))?;
        Ok(model)
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|error| ModelError::Io {
            file: file.clone(),
            error,
        })?;
        Self::from_ron(&text, &file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::record::RecordLayout;

    /// Three classes on one actuator and one cell: class k reads about k at both instants;
    /// class 0 is 5 cm wide, class 1 8 cm, class 2 has no size.
    fn model() -> ClassifierModel {
        let layout = FeatureLayout::new(RecordLayout {
            actuators: 1,
            cells: 1,
        });
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        for k in 0..30 {
            let class = k % 3;
            let v = class as f64 + 0.01 * (k / 3) as f64;
            rows.push(vec![v, v, v, v]);
            labels.push(class);
        }
        let classes = vec![
            ClassInfo {
                name: "small".into(),
                size: Some(SizeRange {
                    min: 0.05,
                    max: 0.05,
                }),
                round: Some(0.05),
            },
            ClassInfo {
                name: "large".into(),
                size: Some(SizeRange {
                    min: 0.08,
                    max: 0.08,
                }),
                round: None,
            },
            ClassInfo {
                name: "empty".into(),
                size: None,
                round: None,
            },
        ];
        ClassifierModel::train(
            layout,
            classes,
            ForestConfig::new(10, 1),
            0.01,
            rows,
            labels,
        )
        .unwrap()
    }

    #[test]
    fn a_model_survives_its_file_and_refuses_another_layout() {
        let m = model();
        let back = ClassifierModel::from_ron(&m.to_ron(), "m.ron").unwrap();
        assert_eq!(back, m);
        let other = FeatureLayout::new(RecordLayout {
            actuators: 2,
            cells: 16,
        });
        assert_eq!(
            back.check_layout(other).unwrap_err().to_string(),
            "the model was trained on 1 actuators and 1 cells, but the hand records 2 actuators and 16 cells"
        );
        back.check_layout(m.layout).unwrap();
    }

    #[test]
    fn bad_model_files_name_what_is_wrong() {
        let text = model().to_ron();
        let e = ClassifierModel::from_ron(&text.replacen("format: 1", "format: 2", 1), "m.ron")
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("m.ron: model format 2, but this tendon reads format 1"),
            "{e}"
        );
        let e =
            ClassifierModel::from_ron(&text.replacen("layout", "layuot", 1), "m.ron").unwrap_err();
        assert!(matches!(e, ModelError::Parse { line: 3, .. }), "{e}");
        let e = ClassifierModel::from_ron(&text.replacen("class: 2", "class: 7", 1), "m.ron")
            .unwrap_err();
        assert!(e.to_string().contains("votes class 7 of 3"), "{e}");
    }

    #[test]
    fn an_aperture_that_contradicts_the_class_retrains_without_it() {
        let m = model();
        // A row of class 0 with an aperture of 8 cm: class 0 is ruled out; of the rest, the
        // closest in feature space is class 1.
        let d = m.decide_by_retraining(&[0.05; 4], Some(0.08)).unwrap();
        assert_eq!((d.class, d.rejected), (1, Some(0)));
        let d = m.decide_by_retraining(&[0.05; 4], Some(0.05)).unwrap();
        assert_eq!((d.class, d.rejected), (0, None));
        assert_eq!(m.decide_by_retraining(&[0.05; 4], None).unwrap().class, 0);
        let e = m.decide_by_retraining(&[0.05; 3], None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a grasp of 3 features, but the model takes 4"
        );
    }

    #[test]
    fn forests_grown_in_advance_decide_as_retraining_does() {
        let m = model();
        let c = Classifier::new(m.clone());
        // Sizes 5 and 8 cm, 1 cm tolerance: below 4, 4–6, 6–7, 7–9, above 9 cm rule out
        // {0, 1}, {1}, {0, 1}, {0}, {0, 1}: three distinct sets.
        assert_eq!(c.prepared(), 3);
        for k in 0..=120 {
            let a = 0.001 * k as f64;
            for row in [[0.05; 4], [1.0; 4], [1.6; 4], [2.0; 4]] {
                assert_eq!(
                    c.decide(&row, Some(a)).unwrap(),
                    m.decide_by_retraining(&row, Some(a)).unwrap(),
                    "aperture {a}"
                );
            }
        }
    }
}
