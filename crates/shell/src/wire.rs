//! One serialized payload as DDS carries it: a 4-byte encapsulation header (the CDR byte
//! order) and the CDR body, decoded exactly as a subscription decodes it (RustDDS's CDR
//! adapter). For code that holds bytes rather than a DDS sample: fuzzing the intake, reading
//! recordings.
use rustdds::serialization::{deserialize_from_cdr_with_rep_id, to_writer_with_rep_id};
use rustdds::RepresentationIdentifier;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Why a payload did not decode.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    /// Fewer than the 4 header bytes.
    #[error("payload of {0} bytes has no encapsulation header")]
    Short(usize),
    /// A header other than plain CDR, either byte order.
    #[error("encapsulation {0:02x?} is not CDR")]
    Encapsulation([u8; 2]),
    /// The body does not decode as the message type.
    #[error("CDR body does not decode: {0}")]
    Body(String),
}

/// Decodes a payload (header and body) as `T`.
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, WireError> {
    if payload.len() < 4 {
        return Err(WireError::Short(payload.len()));
    }
    let id = [payload[0], payload[1]];
    let rep =
        RepresentationIdentifier::from_bytes(&id).map_err(|_| WireError::Encapsulation(id))?;
    if rep != RepresentationIdentifier::CDR_LE && rep != RepresentationIdentifier::CDR_BE {
        return Err(WireError::Encapsulation(id));
    }
    deserialize_from_cdr_with_rep_id::<T>(&payload[4..], rep)
        .map(|(v, _)| v)
        .map_err(|e| WireError::Body(e.to_string()))
}

/// Encodes `msg` as a little-endian CDR payload, as our publishers send it.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    // Writing into a Vec cannot fail; a message type serde cannot express as CDR would be a
    // bug in the message definitions, caught by their golden tests.
    to_writer_with_rep_id(&mut out, msg, RepresentationIdentifier::CDR_LE)
        .expect("message types serialize to CDR");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_msgs::builtin_interfaces::Time;
    use hetpatrol_msgs::hetpatrol_msgs::WaterSample;

    #[test]
    fn round_trip_and_clear_errors() {
        let t = Time { sec: 7, nanosec: 9 };
        let bytes = encode(&t);
        // Header, then two little-endian 32-bit fields.
        assert_eq!(bytes, [0, 1, 0, 0, 7, 0, 0, 0, 9, 0, 0, 0]);
        assert_eq!(decode::<Time>(&bytes).expect("decodes"), t);
        let mut be = vec![0, 0, 0, 0];
        be.extend([0, 0, 0, 7, 0, 0, 0, 9]);
        assert_eq!(decode::<Time>(&be).expect("big endian"), t);
        assert!(matches!(
            decode::<Time>(&bytes[..3]),
            Err(WireError::Short(3))
        ));
        assert!(matches!(
            decode::<Time>(&[0, 2, 0, 0, 7, 0, 0, 0, 9, 0, 0, 0]),
            Err(WireError::Encapsulation(_))
        ));
        assert!(matches!(
            decode::<WaterSample>(&bytes),
            Err(WireError::Body(_))
        ));
    }
}
