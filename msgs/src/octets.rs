//! `sequence<octet>` fields (`uint8[]` in `.msg`), serialised as one block of bytes.
//!
//! serde sees a `Vec<u8>` as a sequence of numbers, and the CDR encoder then writes (and
//! the decoder reads) a 20 KB image a byte at a time. Through `serialize_bytes` the wire
//! format is the same (a `u32` length, then the bytes) and the copy is one. Formats without
//! a byte type (JSON, YAML) still read and write a list of numbers.
use serde::de::{Error, SeqAccess, Visitor};
use serde::{Deserializer, Serializer};

/// Serialises `v` as bytes.
pub fn serialize<S: Serializer>(v: &[u8], s: S) -> Result<S::Ok, S::Error> {
    s.serialize_bytes(v)
}

/// Deserialises bytes, or a sequence of numbers in formats without bytes.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
    struct Octets;
    impl<'de> Visitor<'de> for Octets {
        type Value = Vec<u8>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a sequence of octets")
        }
        fn visit_bytes<E: Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
            Ok(v.to_vec())
        }
        fn visit_byte_buf<E: Error>(self, v: Vec<u8>) -> Result<Vec<u8>, E> {
            Ok(v)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<u8>, A::Error> {
            let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 20));
            while let Some(b) = seq.next_element()? {
                v.push(b);
            }
            Ok(v)
        }
    }
    d.deserialize_byte_buf(Octets)
}
