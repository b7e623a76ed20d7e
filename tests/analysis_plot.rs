//! PNG output: files are valid PNGs of the announced size, with text drawn from the shipped font.

use hotbed::analysis::schumann::{PackedBed, VelocityReading};
use hotbed::grid::Grid;
use hotbed::plot::{
    field_snapshot_png, line_plot_png, multi_snapshot_png, DepthSlice, Series, LINE_PLOT_SIZE,
};
use std::path::Path;

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |o: usize| u32::from_be_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    (be(16), be(20))
}

fn out_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Keep copies for a person to look at when HOTBED_PLOT_DIR is set.
fn keep(path: &Path) {
    if let Ok(dir) = std::env::var("HOTBED_PLOT_DIR") {
        let _ = std::fs::copy(path, Path::new(&dir).join(path.file_name().unwrap()));
    }
}

fn bubble_field(g: &Grid, zc: f64) -> Vec<f64> {
    (0..g.cells())
        .map(|c| {
            let (i, j, k) = g.ijk(c);
            let p = g.centre(i, j, k);
            let r2 = (p[0] - 0.105).powi(2) + (p[2] - zc).powi(2);
            300.0 + 600.0 * (-r2 / (2.0 * 0.02f64.powi(2))).exp()
        })
        .collect()
}

#[test]
fn snapshots_are_pngs_of_the_right_size() {
    let dir = out_dir();
    let g = Grid::new([30, 2, 80], [0.21, 0.015, 0.6]);
    let f = bubble_field(&g, 0.2);
    let p = dir.path().join("snapshot_T.png");
    let size = field_snapshot_png(&p, &g, &f, DepthSlice::Average, None, "gas T [K]").unwrap();
    assert_eq!(png_size(&p), size);
    keep(&p);
    // The colour map really varies: the file is not a blank image (a blank 8-bit RGB PNG of
    // this size deflates to well under 2 kB).
    assert!(std::fs::metadata(&p).unwrap().len() > 5_000);

    let frames: Vec<(f64, Vec<f64>)> = [0.2, 0.3, 0.4]
        .iter()
        .map(|&t| (t, bubble_field(&g, 0.1 + 0.5 * t)))
        .collect();
    let refs: Vec<(f64, &[f64])> = frames.iter().map(|(t, f)| (*t, f.as_slice())).collect();
    let p = dir.path().join("snapshots_T.png");
    let size = multi_snapshot_png(
        &p,
        &g,
        &refs,
        DepthSlice::Middle,
        Some((300.0, 900.0)),
        "gas temperature [K], 700 K injection",
    )
    .unwrap();
    assert_eq!(png_size(&p), size);
    assert!(size.0 > 3 * 100);
    keep(&p);
    // A wrong-length field is an error naming it, not a panic.
    assert!(field_snapshot_png(&p, &g, &f[1..], DepthSlice::Average, None, "x").is_err());
}

#[test]
fn line_plot_schumann_profile() {
    let dir = out_dir();
    let mut bed = PackedBed {
        eps: 0.4935,
        u: 0.1,
        reading: VelocityReading::Superficial,
        d: 3.95e-3,
        rho: 1000.0,
        cp: 4187.0,
        rho_p: 8400.0,
        cp_p: 385.0,
        h: 1.0,
    };
    bed.h = bed.gunn_h(1e-3, 0.5);
    let mut series = Vec::new();
    for &t in &[1.0, 3.0, 6.0] {
        let pts = (0..=100)
            .map(|m| {
                let z = m as f64 / 100.0;
                (z, bed.solid_theta(z, t))
            })
            .collect();
        series.push(Series::line(&format!("Schumann t = {t} s"), pts));
    }
    let p1 = hotbed::analysis::packed_bed_1d::solve(
        &bed,
        1.0,
        50,
        hotbed::analysis::packed_bed_1d::Scheme::Characteristics,
        &[3.0],
    )
    .unwrap();
    series.push(Series::points(
        "1-D, 50 cells, t = 3 s",
        p1[0]
            .z
            .iter()
            .copied()
            .zip(p1[0].solid.iter().copied())
            .collect(),
    ));
    let p = dir.path().join("schumann_profile.png");
    let size = line_plot_png(&p, &series, "z [m]", "θp [-]", "particle temperature").unwrap();
    assert_eq!(size, LINE_PLOT_SIZE);
    assert_eq!(png_size(&p), LINE_PLOT_SIZE);
    keep(&p);
    assert!(line_plot_png(&p, &[], "x", "y", "empty").is_err());
}
