//! Start values of the coupling inputs, shipped in an FMU's `resources/` ([`RESOURCE`]).
//!
//! At export the bed is known, so each unit's coupling inputs can start at the other unit's
//! initial output fields (the gas's porosity, drag and heat fields at the DEM's initial bed;
//! the DEM's gas fields at the gas's initial state). A master that steps before any exchange
//! (Jacobi from start values) then sees the bed it will get, not porosity 1 and no drag. The
//! unit reads the file at instantiation, starts its inputs there and declares them as the
//! inputs' per-element `start` values in its model description (so the GUID covers them).
//!
//! Format (little endian): the magic `hotbed-start 1\n`, a u32 field count, then per field a
//! u32 name length, the UTF-8 name, a u64 element count and the f64 values.

use std::path::Path;

/// File name under `resources/`.
pub const RESOURCE: &str = "start_inputs.bin";

const MAGIC: &[u8] = b"hotbed-start 1\n";

/// Encode named fields.
pub fn encode(fields: &[(&str, &[f64])]) -> Vec<u8> {
    let n: usize = fields
        .iter()
        .map(|(name, v)| 12 + name.len() + 8 * v.len())
        .sum();
    let mut out = Vec::with_capacity(MAGIC.len() + 4 + n);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(fields.len() as u32).to_le_bytes());
    for (name, v) in fields {
        out.extend_from_slice(&(name.len() as u32).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&(v.len() as u64).to_le_bytes());
        for x in v.iter() {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out
}

/// Decode `bytes` expecting exactly the fields `names`, in this order, of `cells` finite
/// values each. The error says what does not match.
pub fn decode(bytes: &[u8], names: &[&str], cells: usize) -> Result<Vec<Vec<f64>>, String> {
    let body = bytes
        .strip_prefix(MAGIC)
        .ok_or("not a hotbed start-value file (bad magic)")?;
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8], String> {
        let end = at
            .checked_add(n)
            .filter(|&e| e <= body.len())
            .ok_or("truncated")?;
        let s = &body[at..end];
        at = end;
        Ok(s)
    };
    let u32_at = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
    let count = u32_at(take(4)?);
    if count != names.len() {
        return Err(format!("{count} fields, expected {}", names.len()));
    }
    let mut out = Vec::with_capacity(names.len());
    for want in names {
        let len = u32_at(take(4)?);
        let name = take(len)?;
        if name != want.as_bytes() {
            return Err(format!(
                "field `{}` where `{want}` was expected",
                String::from_utf8_lossy(name)
            ));
        }
        let mut n8 = [0u8; 8];
        n8.copy_from_slice(take(8)?);
        let n = u64::from_le_bytes(n8);
        if n != cells as u64 {
            return Err(format!("field `{want}` has {n} values for {cells} cells"));
        }
        let raw = take(8 * cells)?;
        let v: Vec<f64> = raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect();
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("field `{want}`: value {k} is not finite"));
        }
        out.push(v);
    }
    if at != body.len() {
        return Err(format!("{} bytes after the last field", body.len() - at));
    }
    Ok(out)
}

/// The start fields in `resources/` ([`RESOURCE`]) if the file is there: `Ok(None)` without
/// it, an error naming the file when it does not hold `names` x `cells` finite values.
pub fn load(
    resources: Option<&Path>,
    names: &[&str],
    cells: usize,
) -> Result<Option<Vec<Vec<f64>>>, String> {
    let Some(dir) = resources else {
        return Ok(None);
    };
    let path = dir.join(RESOURCE);
    if !path.exists() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    decode(&bytes, names, cells)
        .map(Some)
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let a = [1.0, 2.5, -3.0];
        let b = [0.0, 1e300, 7.0];
        let bytes = encode(&[("a", &a), ("b", &b)]);
        assert_eq!(
            decode(&bytes, &["a", "b"], 3).unwrap(),
            vec![a.to_vec(), b.to_vec()]
        );
        assert!(decode(&bytes, &["a", "c"], 3).unwrap_err().contains("`b`"));
        assert!(decode(&bytes, &["a", "b"], 4)
            .unwrap_err()
            .contains("3 values"));
        assert!(decode(&bytes, &["a"], 3).unwrap_err().contains("2 fields"));
        assert!(decode(&bytes[..bytes.len() - 1], &["a", "b"], 3)
            .unwrap_err()
            .contains("truncated"));
        let mut long = bytes.clone();
        long.push(0);
        assert!(decode(&long, &["a", "b"], 3).unwrap_err().contains("after"));
        assert!(decode(b"junk", &["a"], 1).unwrap_err().contains("magic"));
        let nan = encode(&[("a", &[f64::NAN])]);
        assert!(decode(&nan, &["a"], 1).unwrap_err().contains("not finite"));
        // A huge declared count is refused before anything is allocated.
        let mut huge = encode(&[("a", &[1.0])]);
        let at = MAGIC.len() + 4 + 4 + 1;
        huge[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode(&huge, &["a"], 1).is_err());
    }
}
