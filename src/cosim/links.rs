//! The links of a system: by name when it lists no connections, else its connections, with
//! element-wise ones that cover whole blocks merged into block links.

use crate::master::coupling::Connections;
use crate::master::unit::{base_name, resolve, CoSimUnit};
use crate::system::{split, SystemFile};

/// The links of `spec`'s units: output to input of the same name without connections, else
/// its connections (element-wise ones merged into block links where they cover whole blocks).
pub(super) fn connect(
    spec: &SystemFile,
    units: &[Box<dyn CoSimUnit>],
    file: &str,
) -> Result<Connections, String> {
    if spec.connections.is_empty() {
        Connections::by_name(units)
    } else {
        let index = |n: &str, key: &str| {
            units
                .iter()
                .position(|u| u.name() == n)
                .ok_or_else(|| format!("{file}: {key}: no unit named `{n}`"))
        };
        let mut pairs = Vec::new();
        for c in &spec.connections {
            let (fu, fv) = split(file, "connection.from", &c.from)?;
            let (tu, tv) = split(file, "connection.to", &c.to)?;
            pairs.push((
                index(fu, "connection.from")?,
                fv.to_string(),
                index(tu, "connection.to")?,
                tv.to_string(),
            ));
        }
        let merged = merge_element_pairs(units, pairs);
        log::debug!(
            "{file}: {n} connections as {} links",
            merged.len(),
            n = spec.connections.len()
        );
        Connections::from_pairs(units, &merged)
    }
    .map_err(|e| format!("{file}: {e}"))
}

/// Element-wise connections `a.y[k] -> b.u[k]` that together cover a whole output block and a
/// whole input block, element for element in value-reference order, become one block link:
/// the same values move, with one get and one set call per block instead of one per element
/// (an SSD lists every element: 13 x cells connections for hotbed's units).
fn merge_element_pairs(
    units: &[Box<dyn CoSimUnit>],
    pairs: Vec<(usize, String, usize, String)>,
) -> Vec<(usize, String, usize, String)> {
    use std::collections::HashMap;
    let mut groups: HashMap<(usize, &str, usize, &str), Vec<usize>> = HashMap::new();
    for (i, (a, f, b, t)) in pairs.iter().enumerate() {
        let (bf, bt) = (base_name(f), base_name(t));
        if bf != f.as_str() && bt != t.as_str() {
            groups.entry((*a, bf, *b, bt)).or_default().push(i);
        }
    }
    let mut merged_at: HashMap<usize, (usize, String, usize, String)> = HashMap::new();
    let mut dropped = vec![false; pairs.len()];
    for ((a, bf, b, bt), idx) in groups {
        let (Some(of), Some(ot)) = (
            resolve(units[a].description(), bf),
            resolve(units[b].description(), bt),
        ) else {
            continue;
        };
        if of.len != idx.len() || ot.len != idx.len() || of.len < 2 {
            continue;
        }
        let mut seen = vec![false; of.len];
        let whole = idx.iter().all(|&i| {
            let (_, f, _, t) = &pairs[i];
            match (
                resolve(units[a].description(), f),
                resolve(units[b].description(), t),
            ) {
                (Some(x), Some(y)) if x.len == 1 && y.len == 1 => {
                    let k = x.first_vr.wrapping_sub(of.first_vr) as usize;
                    let ok = k < of.len
                        && y.first_vr.wrapping_sub(ot.first_vr) as usize == k
                        && !seen[k];
                    if ok {
                        seen[k] = true;
                    }
                    ok
                }
                _ => false,
            }
        });
        if whole {
            let first = idx.iter().copied().min().unwrap_or(0);
            for &i in &idx {
                dropped[i] = true;
            }
            merged_at.insert(first, (a, bf.to_string(), b, bt.to_string()));
        }
    }
    let mut out = Vec::new();
    for (i, p) in pairs.into_iter().enumerate() {
        if let Some(m) = merged_at.remove(&i) {
            out.push(m);
        } else if !dropped[i] {
            out.push(p);
        }
    }
    out
}
