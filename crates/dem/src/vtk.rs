//! Particle snapshots as legacy VTK POLYDATA (ASCII): points with id, diameter, velocity,
//! temperature (ParaView: Glyph filter, scale by diameter).

use super::particles::Particles;
use std::io::Write;
use std::path::Path;

/// Write `p` to `path` (particles in id order), under a temporary name and renamed: a full disk
/// or a kill leaves no half frame.
pub fn write_vtk(path: &Path, p: &Particles, time: f64) -> Result<(), String> {
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        path.file_name().unwrap_or_default().to_string_lossy(),
        std::process::id()
    ));
    write_vtk_file(&tmp, p, time)
        .and_then(|_| std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}

fn write_vtk_file(path: &Path, p: &Particles, time: f64) -> Result<(), String> {
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    let f = std::fs::File::create(path).map_err(err)?;
    let mut w = std::io::BufWriter::new(f);
    let n = p.len();
    writeln!(w, "# vtk DataFile Version 3.0").map_err(err)?;
    writeln!(w, "hotbed dem particles t = {time} s").map_err(err)?;
    writeln!(w, "ASCII\nDATASET POLYDATA\nPOINTS {n} double").map_err(err)?;
    for &i in &order {
        let x = p.x[i];
        writeln!(w, "{:e} {:e} {:e}", x[0], x[1], x[2]).map_err(err)?;
    }
    writeln!(w, "VERTICES {n} {}", 2 * n).map_err(err)?;
    for k in 0..n {
        writeln!(w, "1 {k}").map_err(err)?;
    }
    writeln!(w, "POINT_DATA {n}").map_err(err)?;
    writeln!(w, "SCALARS id int 1\nLOOKUP_TABLE default").map_err(err)?;
    for &i in &order {
        writeln!(w, "{}", p.id[i]).map_err(err)?;
    }
    writeln!(w, "SCALARS diameter double 1\nLOOKUP_TABLE default").map_err(err)?;
    for &i in &order {
        writeln!(w, "{:e}", p.diameter[i]).map_err(err)?;
    }
    writeln!(w, "SCALARS temperature double 1\nLOOKUP_TABLE default").map_err(err)?;
    for &i in &order {
        writeln!(w, "{:e}", p.temperature[i]).map_err(err)?;
    }
    writeln!(w, "VECTORS velocity double").map_err(err)?;
    for &i in &order {
        let v = p.v[i];
        writeln!(w, "{:e} {:e} {:e}", v[0], v[1], v[2]).map_err(err)?;
    }
    w.flush().map_err(err)
}
