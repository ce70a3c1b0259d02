//! The one project codec: postcard behind a leading version byte.
//!
//! Every byte string tendon exchanges — commands and states across the plugin boundary, and
//! (later) every zenoh payload — is `[CODEC_VERSION, postcard(value)...]`. postcard is compact
//! and fast but not self-describing, so the version byte is what lets a reader refuse bytes
//! written by an incompatible build instead of misreading them. Bump [`CODEC_VERSION`] whenever
//! a serialised type changes shape.

use serde::{Serialize, de::DeserializeOwned};

/// Version of the byte layout written by [`encode`]; the first byte of every encoded value.
/// 2: arm commands state accelerations and servo setpoints; `InfoMsg` names its host.
/// 3: drivers deliver every sample as a `Reading` (device time, sequence, status), and state
/// messages carry batches of them.
/// 4: descriptions name channels by role and carry a hand's linkage, grasp modes and
/// activation; hand states report linkage, activation, mode and contact; arms take speed,
/// trajectory and payload commands; `InfoMsg` carries the device's mount.
pub const CODEC_VERSION: u8 = 4;

/// Why bytes could not be encoded or decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    #[error("empty message: no codec version byte")]
    Empty,
    #[error("codec version {found} is not the supported version {CODEC_VERSION}")]
    Version { found: u8 },
    #[error("malformed message: {0}")]
    Malformed(String),
}

/// Encodes `value` as the codec version byte followed by its postcard bytes.
pub fn encode<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, CodecError> {
    let buffer = vec![CODEC_VERSION];
    postcard::to_extend(value, buffer).map_err(|e| CodecError::Malformed(e.to_string()))
}

/// Decodes bytes written by [`encode`], refusing another codec version and trailing bytes.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CodecError> {
    let (&version, body) = bytes.split_first().ok_or(CodecError::Empty)?;
    if version != CODEC_VERSION {
        return Err(CodecError::Version { found: version });
    }
    let (value, rest) =
        postcard::take_from_bytes(body).map_err(|e| CodecError::Malformed(e.to_string()))?;
    if !rest.is_empty() {
        return Err(CodecError::Malformed(format!(
            "{} trailing bytes",
            rest.len()
        )));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_leads_with_the_version_byte() {
        let bytes = encode(&(1.5f64, "gripper".to_string(), vec![1u8, 2])).unwrap();
        assert_eq!(bytes[0], CODEC_VERSION);
        let back: (f64, String, Vec<u8>) = decode(&bytes).unwrap();
        assert_eq!(back, (1.5, "gripper".to_string(), vec![1, 2]));
    }

    #[test]
    fn refuses_other_versions_empty_input_and_trailing_bytes() {
        let mut bytes = encode(&7u32).unwrap();
        assert_eq!(decode::<u32>(&[]), Err(CodecError::Empty));
        bytes.push(0);
        assert!(matches!(
            decode::<u32>(&bytes),
            Err(CodecError::Malformed(_))
        ));
        bytes[0] = CODEC_VERSION + 1;
        assert_eq!(
            decode::<u32>(&bytes),
            Err(CodecError::Version {
                found: CODEC_VERSION + 1
            })
        );
    }
}
