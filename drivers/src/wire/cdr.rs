//! CDR encoding as ROS 2 puts it on the wire: a 4-byte encapsulation header (`00 01 00 00`:
//! plain CDR, little-endian) followed by the CDR body, aligned relative to the body's start.
//! The body is cdr-encoding's (RustDDS's codec) through serde.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The encapsulation header of plain CDR, little-endian.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// The encapsulation header of plain CDR, big-endian (accepted when decoding).
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why bytes could not be decoded (or, rarely, a value encoded).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// Fewer than the 4 bytes of the encapsulation header.
    #[error("message of {0} bytes is shorter than the 4-byte CDR header")]
    Short(usize),
    /// An encapsulation other than plain CDR.
    #[error("unsupported CDR encapsulation {0:02x?} (want plain CDR, 00 01 00 00)")]
    Encapsulation([u8; 2]),
    /// The body does not decode as the expected message.
    #[error("malformed {what}: {reason}")]
    Malformed {
        /// The message type.
        what: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// Bytes left over after the message (more than alignment padding).
    #[error("{what}: {extra} bytes left over after the message")]
    Trailing {
        /// The message type.
        what: &'static str,
        /// How many.
        extra: usize,
    },
    /// A message of ours with a version this build does not speak.
    #[error("{what} version {got}; this build speaks version {want}")]
    Version {
        /// The message type.
        what: &'static str,
        /// The version received.
        got: u16,
        /// The version we speak.
        want: u16,
    },
    /// The message decodes but its fields disagree (for example names and positions of
    /// different lengths).
    #[error("invalid {what}: {reason}")]
    Invalid {
        /// The message type.
        what: &'static str,
        /// What was wrong.
        reason: String,
    },
}

/// The short type name used in errors (`JointState` for `cairn_drivers::wire::ros::JointState`).
fn short_name<T>() -> &'static str {
    let full = std::any::type_name::<T>();
    full.rsplit("::").next().unwrap_or(full)
}

/// Encodes `value` as a CDR message (header + little-endian body).
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    match cdr_encoding::to_vec::<T, LittleEndian>(value) {
        Ok(body) => out.extend_from_slice(&body),
        // Serialization of our message types cannot fail: they hold only plain data.
        Err(e) => tracing::error!("CDR encoding of {} failed: {e}", short_name::<T>()),
    }
    out
}

/// Decodes a CDR message (either byte order), rejecting a wrong header, a malformed body,
/// and more than 3 bytes left over (ROS 2 pads messages to 4 bytes).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, WireError> {
    let what = short_name::<T>();
    let (header, body) = bytes.split_at_checked(4).ok_or(WireError::Short(bytes.len()))?;
    let result = match [header[0], header[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => return Err(WireError::Encapsulation(other)),
    };
    let (value, used) = result.map_err(|e| WireError::Malformed { what, reason: e.to_string() })?;
    let extra = body.len().saturating_sub(used);
    if extra > 3 {
        return Err(WireError::Trailing { what, extra });
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, serde::Deserialize)]
    struct Shape {
        color: String,
        x: i32,
        y: i32,
        size: i32,
    }

    #[test]
    fn the_rtps_specification_example() {
        // DDSI-RTPS 2.3, 10.7: ShapeType { "BLUE", 34, 100, 24 }.
        let s = Shape { color: "BLUE".into(), x: 34, y: 100, size: 24 };
        let bytes = encode(&s);
        assert_eq!(
            bytes,
            [
                0x00, 0x01, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x42, 0x4c, 0x55, 0x45, 0x00, 0x00, 0x00, 0x00, 0x22,
                0x00, 0x00, 0x00, 0x64, 0x00, 0x00, 0x00, 0x18, 0x00, 0x00, 0x00
            ]
        );
        assert_eq!(decode::<Shape>(&bytes).unwrap(), s);
    }

    #[test]
    fn bad_headers_and_leftovers() {
        assert_eq!(decode::<Shape>(&[0, 1]), Err(WireError::Short(2)));
        assert_eq!(decode::<Shape>(&[0, 7, 0, 0, 1]), Err(WireError::Encapsulation([0, 7])));
        let mut b = encode(&Shape { color: "R".into(), x: 1, y: 2, size: 3 });
        b.extend_from_slice(&[0; 8]);
        assert!(matches!(decode::<Shape>(&b), Err(WireError::Trailing { extra: 8, .. })));
        assert!(matches!(decode::<Shape>(&b[..9]), Err(WireError::Malformed { what: "Shape", .. })));
    }
}
