//! cosim.csv: which output elements are recorded ([`columns`]: by default every element of the
//! blocks up to [`RECORD_BLOCK_LIMIT`]) and the file written row by row ([`Csv`]), so that
//! memory stays small however long the run.

use crate::master::coupling::System;
use crate::master::unit::{base_name, blocks, resolve, Block, CoSimUnit};
use crate::master::MasterError;
use crate::system::split;
use modeldescription::{BaseType, Causality};
use std::path::{Path, PathBuf};

/// Output blocks of at most this many elements are recorded element by element in cosim.csv
/// by default (`y[1]`, `y[2]`, ...); larger ones are field blocks, recorded only when named
/// in `record`.
pub const RECORD_BLOCK_LIMIT: usize = 32;

/// cosim.csv is flushed to the disk at least this often while a run goes on.
pub const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_millis(200);

/// One recorded column: unit, header, base type, value reference.
pub(super) struct Column {
    unit: usize,
    header: String,
    ty: BaseType,
    vr: u32,
}

/// Every element of `b` as (name, value reference), with its model-description name.
fn element_columns(u: &dyn CoSimUnit, k: usize, b: &Block, out: &mut Vec<Column>) {
    let md = u.description();
    for v in md.model_variables.iter().filter(|v| {
        v.base_type() == b.ty
            && v.value_reference >= b.first_vr
            && v.value_reference < b.first_vr + b.len as u32
            && (v.name == b.name || base_name(&v.name) == b.name)
    }) {
        out.push(Column {
            unit: k,
            header: format!("{}.{}", u.name(), v.name),
            ty: b.ty,
            vr: v.value_reference,
        });
    }
}

/// The columns `record` names (every element of output blocks up to [`RECORD_BLOCK_LIMIT`]
/// without it).
pub(super) fn columns(
    file: &str,
    units: &[Box<dyn CoSimUnit>],
    record: &Option<Vec<String>>,
) -> Result<Vec<Column>, String> {
    let mut cols = Vec::new();
    match record {
        None => {
            for (k, u) in units.iter().enumerate() {
                for b in blocks(u.description()).values() {
                    if b.causality == Causality::Output && b.len <= RECORD_BLOCK_LIMIT {
                        element_columns(u.as_ref(), k, b, &mut cols);
                    }
                }
            }
        }
        Some(list) => {
            for item in list {
                let (un, vn) = split(file, "record", item)?;
                let k = units
                    .iter()
                    .position(|u| u.name() == un)
                    .ok_or_else(|| format!("{file}: record: \"{item}\": no unit named `{un}`"))?;
                let b = resolve(units[k].description(), vn).ok_or_else(|| {
                    format!("{file}: record: \"{item}\": `{un}` has no variable or block `{vn}`")
                })?;
                element_columns(units[k].as_ref(), k, &b, &mut cols);
            }
        }
    }
    Ok(cols)
}

/// A CSV field: numbers as they are, booleans 1/0, strings quoted when they need it.
fn csv_string(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// cosim.csv, written row by row.
pub(super) struct Csv {
    path: PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    flushed: std::time::Instant,
    line: String,
}

impl Csv {
    pub(super) fn create(path: PathBuf) -> Result<Csv, String> {
        let f = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Csv {
            path,
            w: std::io::BufWriter::new(f),
            flushed: std::time::Instant::now(),
            line: String::new(),
        })
    }

    pub(super) fn path(&self) -> &Path {
        &self.path
    }

    /// Write the header line: `t` and each column's name.
    pub(super) fn header(&mut self, cols: &[Column]) -> Result<(), String> {
        self.line.push('t');
        for c in cols {
            self.line.push(',');
            self.line.push_str(&csv_string(&c.header));
        }
        self.line.push('\n');
        self.put()
    }

    /// Write the line (and clear it); flush when the last flush is [`FLUSH_EVERY`] old.
    fn put(&mut self) -> Result<(), String> {
        use std::io::Write;
        let r = self.w.write_all(self.line.as_bytes());
        self.line.clear();
        r.map_err(|e| format!("{}: {e}", self.path.display()))?;
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Compute the row at `t` into the line and write it.
    pub(super) fn row(&mut self, sys: &mut System, cols: &[Column], t: f64) -> Result<(), String> {
        row(sys, cols, t, &mut self.line).map_err(|e| e.to_string())?;
        self.put()
    }

    pub(super) fn flush(&mut self) -> Result<(), String> {
        use std::io::Write;
        self.flushed = std::time::Instant::now();
        self.w
            .flush()
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

fn row(sys: &mut System, cols: &[Column], t: f64, csv: &mut String) -> Result<(), MasterError> {
    csv.push_str(&format!("{t}"));
    for c in cols {
        let u = &mut sys.units[c.unit];
        let cell = match c.ty {
            BaseType::Real => {
                let mut v = [0.0];
                u.get_real(&[c.vr], &mut v)?;
                format!("{}", v[0])
            }
            BaseType::Integer => {
                let mut v = [0];
                u.get_integer(&[c.vr], &mut v)?;
                format!("{}", v[0])
            }
            BaseType::Boolean => {
                let mut v = [false];
                u.get_boolean(&[c.vr], &mut v)?;
                (if v[0] { "1" } else { "0" }).to_string()
            }
            BaseType::String => csv_string(&u.get_strings(&[c.vr])?.pop().unwrap_or_default()),
        };
        csv.push(',');
        csv.push_str(&cell);
    }
    csv.push('\n');
    Ok(())
}
