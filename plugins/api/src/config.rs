//! Checking a driver's config against its schema — which is its `Config` type: the config
//! text is deserialised with ron on the plugin side, where the type lives, and a failure is
//! reported with its 1-based line and column *within the config text*; the host maps those
//! back to the rig file.

use serde::{Deserialize, Serialize, de::DeserializeOwned};

/// A config that does not fit its driver's schema.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{line}:{col}: {message}")]
pub struct ConfigError {
    pub message: String,
    /// 1-based line within the config text.
    pub line: usize,
    /// 1-based column (in characters) within the config text.
    pub col: usize,
}

/// The RON dialect of tendon's files (rig, tree, world) and of driver configs: plain RON with
/// `implicit_some`, so an optional field is written `width: 0.03`, not `width: Some(0.03)`.
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Deserialises a driver config from RON text (in the dialect of [`ron_options`]).
pub fn parse_config<C: DeserializeOwned>(text: &str) -> Result<C, ConfigError> {
    ron_options().from_str(text).map_err(|e| ConfigError {
        message: e.code.to_string(),
        line: e.span.start.line,
        col: e.span.start.col,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct GripperConfig {
        fingers: u32,
    }

    #[test]
    fn reports_where_in_the_config_it_fails() {
        let err = parse_config::<GripperConfig>("(\n  fingers: \"two\",\n)").unwrap_err();
        assert_eq!(err.line, 2);
        assert!((10..=12).contains(&err.col), "col {}", err.col);
        assert!(err.message.contains("Expected"), "{}", err.message);
    }
}
