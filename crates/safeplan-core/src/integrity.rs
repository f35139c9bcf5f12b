//! The envelope of every saved object: a format tag, the payload and a CRC-32 of both, so that a
//! damaged file is refused instead of read as another planner or estimator.
//!
//! Layout: `tag (8 bytes) | payload | crc32(tag | payload) (4 bytes, little-endian)`. CRC-32
//! detects every error burst of up to 32 bits, so every change of one byte (and of up to four
//! consecutive bytes) is refused; a checksum is no defence against deliberate forgery, which the
//! structural checks of each loader narrow but cannot exclude.

use crate::error::{Error, Result};

/// Bytes of the checksum at the end of a sealed payload.
const CHECKSUM_BYTES: usize = 4;

/// `tag | payload | crc32(tag | payload)`.
pub(crate) fn seal(tag: &[u8; 8], payload: &[u8]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(tag.len() + payload.len() + CHECKSUM_BYTES);
    bytes.extend_from_slice(tag);
    bytes.extend_from_slice(payload);
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    bytes
}

/// The payload of bytes made by [`seal`] with `tag`.
///
/// # Errors
/// [`Error::Corrupt`] when the bytes do not start with `tag` (another format or another kind of
/// object, named `what` in the message) or when the checksum does not match.
pub(crate) fn open<'a>(tag: &[u8; 8], bytes: &'a [u8], what: &str) -> Result<&'a [u8]> {
    if !bytes.starts_with(tag) {
        return Err(Error::Corrupt(format!("not {what} saved in this format (saved by another version of safeplan, or not {what})")));
    }
    if bytes.len() < tag.len() + CHECKSUM_BYTES {
        return Err(Error::Corrupt(format!("the bytes of {what} are truncated")));
    }
    let (body, crc) = bytes.split_at(bytes.len() - CHECKSUM_BYTES);
    let stored = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if crc32fast::hash(body) != stored {
        return Err(Error::Corrupt(format!("the bytes of {what} are damaged: their checksum does not match their contents")));
    }
    Ok(&body[tag.len()..])
}

/// `value` saved in the envelope of `tag`: its postcard bytes, sealed ([`seal`]). For the small
/// objects that pickle on their own (dynamics, fields, adversaries).
pub fn seal_value<T: serde::Serialize>(tag: &[u8; 8], value: &T) -> Vec<u8> {
    seal(tag, &postcard::to_allocvec(value).expect("plain numbers and vectors always serialise"))
}

/// The value saved by [`seal_value`] with `tag`.
///
/// # Errors
/// [`Error::Corrupt`] for bytes of another format, damaged bytes (the checksum does not match)
/// or a payload that does not decode. A decoded value still needs the checks of its
/// constructor.
pub fn open_value<T: serde::de::DeserializeOwned>(tag: &[u8; 8], bytes: &[u8], what: &str) -> Result<T> {
    let body = open(tag, bytes, what)?;
    postcard::from_bytes(body).map_err(|e| Error::Corrupt(format!("the bytes cannot be read as {what}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sealed_values_round_trip_and_damage_is_refused() {
        let tag = b"sptest\x00\x02";
        let value = (vec![0.5f64, -1.0, 1e300], 7u32);
        let bytes = seal_value(tag, &value);
        assert_eq!(open_value::<(Vec<f64>, u32)>(tag, &bytes, "test value").unwrap(), value);
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x04;
            assert!(matches!(open_value::<(Vec<f64>, u32)>(tag, &bad, "test value"), Err(Error::Corrupt(_))), "byte {i} accepted");
        }
        assert!(open_value::<(Vec<f64>, u32)>(b"sptest\x00\x03", &bytes, "test value").is_err());
    }

    #[test]
    fn every_one_byte_change_is_refused() {
        let tag = b"sptest\x00\x01";
        let payload: Vec<u8> = (0..300u32).map(|i| (i * 37 % 251) as u8).collect();
        let sealed = seal(tag, &payload);
        assert_eq!(open(tag, &sealed, "a test object").unwrap(), payload.as_slice());
        for i in 0..sealed.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut bad = sealed.clone();
                bad[i] ^= flip;
                assert!(matches!(open(tag, &bad, "a test object"), Err(Error::Corrupt(_))), "byte {i} ^ {flip:#x} accepted");
            }
        }
        assert!(open(tag, &sealed[..sealed.len() - 1], "a test object").is_err());
        assert!(open(tag, &sealed[..10], "a test object").is_err());
        assert!(open(b"sptest\x00\x02", &sealed, "a test object").is_err());
    }
}
