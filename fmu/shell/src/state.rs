//! Serialized FMU states: the byte format of fmi2SerializeFMUstate.
//!
//! Layout (all integers little endian):
//!
//! | field            | size          |
//! |------------------|---------------|
//! | magic `HBFMI2ST` | 8             |
//! | format version   | u32           |
//! | model identifier | u32 length + UTF-8 bytes |
//! | GUID             | u32 length + UTF-8 bytes |
//! | machine state    | u8 ([`crate::MachineState`] code) |
//! | payload length   | u64           |
//! | payload          | bincode 1.3 (fixed-width ints) of `U::State` |
//! | checksum         | u64 FNV-1a 64 over every byte before it |
//!
//! A buffer of another unit (model identifier) or another build/scene (GUID), a truncated or a
//! corrupted one is rejected with a message saying which check failed.

use crate::hash::fnv1a64;
use bincode::Options;
use serde::{de::DeserializeOwned, Serialize};

/// First 8 bytes of every serialized state.
pub const MAGIC: [u8; 8] = *b"HBFMI2ST";
/// Version of the layout above.
pub const FORMAT_VERSION: u32 = 1;

fn options() -> impl Options {
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .with_little_endian()
}

/// Encode a state.
pub fn encode<S: Serialize>(
    model_identifier: &str,
    guid: &str,
    machine: u8,
    state: &S,
) -> Result<Vec<u8>, String> {
    let payload = options()
        .serialize(state)
        .map_err(|e| format!("cannot encode the unit state: {e}"))?;
    let mut out = Vec::with_capacity(payload.len() + 64 + model_identifier.len() + guid.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    for s in [model_identifier, guid] {
        out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        out.extend_from_slice(s.as_bytes());
    }
    out.push(machine);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(out)
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                format!(
                    "truncated buffer: {} bytes, {what} needs bytes {}..{}",
                    self.bytes.len(),
                    self.pos,
                    self.pos as u128 + n as u128
                )
            })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }
    fn text(&mut self, what: &str) -> Result<&'a str, String> {
        let n = self.u32(what)? as usize;
        let b = self.take(n, what)?;
        std::str::from_utf8(b).map_err(|_| format!("{what} is not UTF-8 (corrupted buffer)"))
    }
}

/// The model identifier and GUID a state made by [`encode`] says it belongs to (read from its
/// header only; [`decode`] then checks everything else).
pub fn identity(bytes: &[u8]) -> Result<(&str, &str), String> {
    let mut r = Reader { bytes, pos: 0 };
    if r.take(8, "magic")? != MAGIC {
        return Err("not a serialized hotbed FMU state (bad magic bytes)".into());
    }
    r.u32("format version")?;
    Ok((r.text("model identifier")?, r.text("GUID")?))
}

/// Decode a state made by [`encode`] for the same model identifier and GUID; returns the
/// machine-state code and the unit state.
pub fn decode<S: DeserializeOwned>(
    bytes: &[u8],
    model_identifier: &str,
    guid: &str,
) -> Result<(u8, S), String> {
    let mut r = Reader { bytes, pos: 0 };
    if r.take(8, "magic")? != MAGIC {
        return Err("not a serialized hotbed FMU state (bad magic bytes)".into());
    }
    let version = r.u32("format version")?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "serialized state format version {version}, this FMU reads {FORMAT_VERSION}"
        ));
    }
    let id = r.text("model identifier")?;
    if id != model_identifier {
        return Err(format!(
            "serialized state is of model {id:?}, this FMU is {model_identifier:?}"
        ));
    }
    let g = r.text("GUID")?;
    if g != guid {
        return Err(format!(
            "serialized state has GUID {g}, this instance has GUID {guid}"
        ));
    }
    let machine = r.take(1, "machine state")?[0];
    let len = r.u64("payload length")?;
    let len = usize::try_from(len).map_err(|_| format!("payload length {len} too large"))?;
    let payload = r.take(len, "payload")?;
    let body_end = r.pos;
    let sum = r.u64("checksum")?;
    if r.pos != bytes.len() {
        return Err(format!(
            "{} trailing bytes after the checksum",
            bytes.len() - r.pos
        ));
    }
    if fnv1a64(&bytes[..body_end]) != sum {
        return Err("checksum mismatch: the serialized state is corrupted".into());
    }
    let state = options()
        .with_limit(len as u64)
        .reject_trailing_bytes()
        .deserialize(payload)
        .map_err(|e| format!("cannot decode the unit state: {e}"))?;
    Ok((machine, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_rejections() {
        let state = (1.5f64, vec![1u32, 2, 3], String::from("x"));
        let b = encode("m", "{g}", 3, &state).unwrap();
        let (m, s): (u8, (f64, Vec<u32>, String)) = decode(&b, "m", "{g}").unwrap();
        assert_eq!((m, s), (3, state));
        assert!(decode::<(f64, Vec<u32>, String)>(&b, "other", "{g}").is_err());
        assert!(decode::<(f64, Vec<u32>, String)>(&b, "m", "{h}").is_err());
        for n in 0..b.len() {
            assert!(decode::<(f64, Vec<u32>, String)>(&b[..n], "m", "{g}").is_err());
        }
        let mut c = b.clone();
        let k = c.len() - 12;
        c[k] ^= 1;
        let e = decode::<(f64, Vec<u32>, String)>(&c, "m", "{g}").unwrap_err();
        assert!(e.contains("checksum"), "{e}");
    }
}
