//! Physical quantities in scene files.
//!
//! A quantity is written either as a plain number in SI units (`diameter = 0.002`) or as a string
//! with a unit (`diameter = "2 mm"`). A unit of the wrong dimension (`diameter = "2 kg"`) is an
//! error that names the value and the units the key accepts; [`crate::scene`] adds the key.

use serde::{de, Deserializer};
use std::fmt;

/// One physical dimension and the units accepted for it, with their factor to SI.
#[derive(Clone, Copy, Debug)]
pub struct Dim {
    pub name: &'static str,
    pub si: &'static str,
    pub units: &'static [(&'static str, f64)],
}

macro_rules! dims {
    ($($id:ident = $name:literal, $si:literal, [$(($u:literal, $f:expr)),* $(,)?]);* $(;)?) => {
        $(pub const $id: Dim = Dim { name: $name, si: $si, units: &[$(($u, $f)),*] };)*
    };
}

dims! {
    LENGTH = "length", "m", [("m", 1.0), ("cm", 1e-2), ("mm", 1e-3), ("um", 1e-6)];
    TIME = "time", "s", [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0), ("h", 3600.0)];
    VELOCITY = "velocity", "m/s", [("m/s", 1.0), ("cm/s", 1e-2), ("mm/s", 1e-3)];
    DENSITY = "density", "kg/m3", [("kg/m3", 1.0), ("g/cm3", 1e3)];
    TEMPERATURE = "temperature", "K", [("K", 1.0)];
    PRESSURE = "pressure", "Pa", [("Pa", 1.0), ("kPa", 1e3), ("bar", 1e5)];
    VISCOSITY = "dynamic viscosity", "Pa s", [("Pa s", 1.0), ("mPa s", 1e-3)];
    CONDUCTIVITY = "thermal conductivity", "W/(m K)", [("W/(m K)", 1.0), ("W/m K", 1.0), ("W/mK", 1.0)];
    HEAT_CAPACITY = "specific heat capacity", "J/(kg K)", [("J/(kg K)", 1.0), ("J/kg K", 1.0), ("J/kgK", 1.0), ("kJ/(kg K)", 1e3)];
    STIFFNESS = "spring stiffness", "N/m", [("N/m", 1.0), ("kN/m", 1e3)];
    MASS_FLUX = "mass flux", "kg/(m2 s)", [("kg/(m2 s)", 1.0), ("kg/m2 s", 1.0)];
    MOLAR_MASS = "molar mass", "kg/mol", [("kg/mol", 1.0), ("g/mol", 1e-3)];
    ACCELERATION = "acceleration", "m/s2", [("m/s2", 1.0)];
}

/// Parse `"2 mm"` (or `"2mm"`) as a quantity of dimension `dim`, in SI.
pub fn parse(text: &str, dim: &Dim) -> Result<f64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    // "1e-3 m": 'e' belongs to the number only when followed by a digit or sign.
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number with a unit", quote(text)))?;
    let unit = unit.trim();
    if unit.is_empty() {
        return Ok(value);
    }
    dim.units
        .iter()
        .find(|(u, _)| *u == unit)
        .map(|(_, f)| value * f)
        .ok_or_else(|| {
            let ok: Vec<&str> = dim.units.iter().map(|(u, _)| *u).collect();
            format!(
                "`{}`: unit `{}` is not a {} (use one of: {})",
                quote(text),
                quote(unit),
                dim.name,
                ok.join(", ")
            )
        })
}

/// `--checkpoint-interval` and other command-line times: a number in seconds or a time with a
/// unit, as a scene file takes it (`600`, `"10 min"`, `1s`); finite and >= 0.
pub fn parse_time_arg(text: &str) -> Result<f64, String> {
    let v = parse(text, &TIME)?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!("`{}`: must be a finite time >= 0", quote(text)));
    }
    Ok(v)
}

/// Most bytes of any one input value a message quotes.
pub const QUOTE_LIMIT: usize = 200;
/// Most bytes of one line of a message (a parser's error quotes the input's line).
pub const LINE_LIMIT: usize = 300;
/// Most bytes of a whole message.
pub const MESSAGE_LIMIT: usize = 2000;

/// Push `c` escaped if it is a control character (NUL, ESC, CR, ... as `\0`, `\u{1b}`).
fn push_escaped(out: &mut String, c: char) {
    match c {
        '\0' => out.push_str("\\0"),
        '\n' => out.push_str("\\n"),
        '\r' => out.push_str("\\r"),
        '\t' => out.push_str("\\t"),
        c if c.is_control()
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}') =>
        {
            out.push_str(&format!("\\u{{{:x}}}", c as u32))
        }
        c => out.push(c),
    }
}

/// `s` escaped (control characters as `\0`, `\n`, `\u{1b}`) and cut to at most `limit`
/// bytes of the input, saying how many were left out.
fn cut(s: &str, limit: usize) -> String {
    let mut out = String::new();
    for (i, c) in s.char_indices() {
        if i >= limit {
            out.push_str(&format!("... ({} more bytes)", s.len() - i));
            return out;
        }
        push_escaped(&mut out, c);
    }
    out
}

/// An input value as a message may quote it: control characters escaped, at most
/// [`QUOTE_LIMIT`] bytes of it.
pub fn quote(s: &str) -> String {
    cut(s, QUOTE_LIMIT)
}

/// A whole message as it may be shown: control characters escaped (its line breaks kept),
/// each line cut to [`LINE_LIMIT`] bytes, at most [`MESSAGE_LIMIT`] bytes in all.
pub fn bounded(msg: &str) -> String {
    let mut out = String::new();
    for (n, line) in msg.split('\n').enumerate() {
        if out.len() >= MESSAGE_LIMIT {
            out.push_str("\n... (message cut)");
            break;
        }
        if n > 0 {
            out.push('\n');
        }
        out.push_str(&cut(line, LINE_LIMIT));
    }
    out
}

/// serde `deserialize_with` for a fixed-length array: exactly `N` elements (serde's arrays
/// read from TOML drop extra elements without a word).
pub fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: serde::Deserialize<'de>,
{
    let v: Vec<T> = serde::Deserialize::deserialize(d)?;
    let n = v.len();
    v.try_into()
        .map_err(|_| de::Error::custom(format!("{n} elements, expected exactly {N}")))
}

/// [`exact`] for each array of a list (`size_distribution = [[0.002, 0.5], ...]`).
pub fn exact_vec<'de, D, T, const N: usize>(d: D) -> Result<Vec<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: serde::Deserialize<'de>,
{
    let v: Vec<Vec<T>> = serde::Deserialize::deserialize(d)?;
    v.into_iter()
        .enumerate()
        .map(|(k, x)| {
            let n = x.len();
            x.try_into().map_err(|_| {
                de::Error::custom(format!("[{k}]: {n} elements, expected exactly {N}"))
            })
        })
        .collect()
}

/// A TOML parse or type error as a message: the dotted key it is about (`domain.cells`,
/// `gas.nozzles[0].velocity`, `particles.bed.count`) when the text shows it, then the
/// parser's message, bounded (see [`bounded`]).
pub fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = bounded(e.to_string().trim_end());
    match e.span().and_then(|r| key_at(text, r.start)) {
        Some(k) => format!("key `{}`: {msg}", quote(&k)),
        None => msg,
    }
}

/// The dotted key whose value (or key) starts at byte `at` of a TOML document, from its table
/// headers, inline tables and keys; None where it cannot tell. A small lexer: strings and
/// comments are skipped, arrays of tables are counted (`nozzles[1]`).
pub fn key_at(text: &str, at: usize) -> Option<String> {
    let b = text.as_bytes();
    let at = at.min(b.len());
    let mut header: Vec<String> = Vec::new();
    let mut aot: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    // Open inline tables: (their key, the array depth outside them).
    let mut inline: Vec<(Vec<String>, usize)> = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    let mut arrays = 0usize;
    let mut expect_key = true;
    let mut i = 0;
    while i < at {
        let c = b[i];
        match c {
            b' ' | b'\t' | b'\r' => i += 1,
            b'\n' => {
                if inline.is_empty() && arrays == 0 {
                    expect_key = true;
                }
                i += 1;
            }
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'[' if expect_key && inline.is_empty() && arrays == 0 => {
                let double = b.get(i + 1) == Some(&b'[');
                let start = i + if double { 2 } else { 1 };
                let end = start + text[start..].find(']')?;
                let name = parse_key(&text[start..end])?;
                if at <= end {
                    return Some(name.join("."));
                }
                let mut h = name.clone();
                if double {
                    let joined = name.join(".");
                    let k = aot.entry(joined).or_insert(0);
                    if let Some(last) = h.last_mut() {
                        last.push_str(&format!("[{k}]"));
                    }
                    *k += 1;
                }
                header = h;
                cur.clear();
                i = end + if double { 2 } else { 1 };
            }
            _ if expect_key && c != b'}' && c != b']' => {
                // A key, up to its `=`.
                let eq = scan_key_end(b, i)?;
                cur = parse_key(&text[i..eq])?;
                expect_key = false;
                i = eq + 1;
            }
            b'"' | b'\'' => i = skip_string(b, i),
            b'{' => {
                inline.push((std::mem::take(&mut cur), arrays));
                arrays = 0;
                expect_key = true;
                i += 1;
            }
            b'}' => {
                let (k, a) = inline.pop()?;
                cur = k;
                arrays = a;
                expect_key = false;
                i += 1;
            }
            b'[' => {
                arrays += 1;
                i += 1;
            }
            b']' => {
                arrays = arrays.saturating_sub(1);
                i += 1;
            }
            b',' => {
                if !inline.is_empty() && arrays == 0 {
                    expect_key = true;
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    if expect_key && at < b.len() && !matches!(b[at], b'[' | b'}' | b']' | b'#' | b'\n') {
        // The span is a key itself (an unknown or repeated key): name that one.
        if let Some(eq) = scan_key_end(b, at) {
            if let Some(k) = parse_key(&text[at..eq]) {
                cur = k;
            }
        }
    }
    let mut path = header;
    for (k, _) in &inline {
        path.extend(k.iter().cloned());
    }
    path.extend(cur);
    (!path.is_empty()).then(|| path.join("."))
}

/// The index of the `=` that ends the key starting at `i` (None: a line break or the end
/// first).
fn scan_key_end(b: &[u8], mut i: usize) -> Option<usize> {
    while i < b.len() {
        match b[i] {
            b'=' => return Some(i),
            b'\n' => return None,
            b'"' | b'\'' => i = skip_string(b, i),
            _ => i += 1,
        }
    }
    None
}

/// The index after the string starting at `i` (basic or literal, one line or three quotes).
fn skip_string(b: &[u8], i: usize) -> usize {
    let q = b[i];
    let triple = b.len() >= i + 3 && b[i + 1] == q && b[i + 2] == q;
    let mut j = i + if triple { 3 } else { 1 };
    while j < b.len() {
        if q == b'"' && b[j] == b'\\' {
            j += 2;
            continue;
        }
        if b[j] == q && (!triple || (b.len() >= j + 3 && b[j + 1] == q && b[j + 2] == q)) {
            return j + if triple { 3 } else { 1 };
        }
        if !triple && b[j] == b'\n' {
            return j;
        }
        j += 1;
    }
    b.len()
}

/// The parts of a dotted key (`a.b`, `"a.b".c`), quotes removed.
fn parse_key(s: &str) -> Option<Vec<String>> {
    let mut parts = Vec::new();
    let mut part = String::new();
    let mut chars = s.trim().chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' | '\'' => {
                for d in chars.by_ref() {
                    if d == c {
                        break;
                    }
                    part.push(d);
                }
            }
            '.' => parts.push(std::mem::take(&mut part)),
            c if c.is_whitespace() => {}
            c => part.push(c),
        }
    }
    parts.push(part);
    (!parts.iter().any(String::is_empty)).then_some(parts)
}

struct QVisitor(&'static Dim);

impl de::Visitor<'_> for QVisitor {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a {} as a number in {} or a string like \"1 {}\"",
            self.0.name, self.0.si, self.0.si
        )
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        parse(v, self.0).map_err(E::custom)
    }
}

macro_rules! deserializers {
    ($($f:ident => $d:ident),* $(,)?) => {
        $(
            #[doc = concat!("serde `deserialize_with` for a ", stringify!($d), " quantity.")]
            pub fn $f<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
                d.deserialize_any(QVisitor(&$d))
            }
        )*
    };
}

deserializers! {
    length => LENGTH, time => TIME, velocity => VELOCITY, density => DENSITY,
    temperature => TEMPERATURE, pressure => PRESSURE, viscosity => VISCOSITY,
    conductivity => CONDUCTIVITY, heat_capacity => HEAT_CAPACITY, stiffness => STIFFNESS,
    mass_flux => MASS_FLUX, molar_mass => MOLAR_MASS,
}

/// `deserialize_with` for an optional quantity.
pub mod opt {
    use super::*;
    macro_rules! opt_deserializers {
        ($($f:ident => $d:ident),* $(,)?) => {
            $(
                pub fn $f<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
                    d.deserialize_any(QVisitor(&$d)).map(Some)
                }
            )*
        };
    }
    opt_deserializers! { length => LENGTH, time => TIME, stiffness => STIFFNESS, temperature => TEMPERATURE, density => DENSITY }
}

/// Seconds as H:MM:SS (negative: 0:00:00).
pub fn hms(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn parses_units() {
        assert_eq!(parse("2 mm", &LENGTH).unwrap(), 0.002);
        assert_eq!(parse("2mm", &LENGTH).unwrap(), 0.002);
        assert_eq!(parse("1e-3 m", &LENGTH).unwrap(), 1e-3);
        assert_eq!(parse("0.5", &LENGTH).unwrap(), 0.5);
        let e = parse("2 kg", &LENGTH).unwrap_err();
        assert!(e.contains("kg") && e.contains("length"), "{e}");
    }
}
