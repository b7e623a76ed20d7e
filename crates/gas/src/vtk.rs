//! Legacy VTK snapshots of the gas grid (STRUCTURED_POINTS, cell data eps, p, T, rho, u).

use super::GasSolver;
use std::fmt::Write as _;
use std::path::Path;

/// Write `dir/<name>_<index>.vtk` with the cell fields of `gas`; returns the file path.
pub fn write_snapshot(
    gas: &GasSolver,
    dir: &Path,
    name: &str,
    index: usize,
) -> std::io::Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)?;
    let g = gas.grid();
    let n = g.n;
    let h = g.dx();
    let cells = g.cells();
    let mut s = String::with_capacity(cells * 80);
    let _ = writeln!(s, "# vtk DataFile Version 3.0");
    let _ = writeln!(s, "hotbed gas t = {} s", gas.time());
    let _ = writeln!(s, "ASCII\nDATASET STRUCTURED_POINTS");
    let _ = writeln!(s, "DIMENSIONS {} {} {}", n[0] + 1, n[1] + 1, n[2] + 1);
    let _ = writeln!(s, "ORIGIN 0 0 0");
    let _ = writeln!(s, "SPACING {} {} {}", h[0], h[1], h[2]);
    let _ = writeln!(s, "CELL_DATA {cells}");
    let mut buf = vec![0.0; cells];
    let scalar = |s: &mut String, name: &str, v: &[f64]| {
        let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
        for x in v {
            let _ = writeln!(s, "{x}");
        }
    };
    gas.porosity_into(&mut buf);
    scalar(&mut s, "eps", &buf);
    gas.pressure_into(&mut buf);
    scalar(&mut s, "p", &buf);
    gas.temperature_into(&mut buf);
    scalar(&mut s, "T", &buf);
    gas.density_into(&mut buf);
    scalar(&mut s, "rho", &buf);
    let u = [gas.velocity(0), gas.velocity(1), gas.velocity(2)];
    let _ = writeln!(s, "VECTORS u double");
    for c in 0..cells {
        let _ = writeln!(s, "{} {} {}", u[0][c], u[1][c], u[2][c]);
    }
    let path = dir.join(format!("{name}_{index:05}.vtk"));
    // A temporary name, then a rename: a full disk or a kill leaves no half frame.
    let tmp = dir.join(format!(".{name}_{index:05}.vtk.{}.tmp", std::process::id()));
    std::fs::write(&tmp, s)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })?;
    Ok(path)
}
