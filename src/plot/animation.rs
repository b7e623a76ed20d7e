//! Animated GIFs of a run: porosity and gas temperature side by side on an x-z slice, one frame
//! per snapshot, each field on one colour scale for the whole animation.

use super::field::{
    colour_range, draw_colour_bar, draw_panel, panel_width, BAR_W, PANEL_H, TITLE_H,
};
use super::{ensure_font, xz_plane, DepthSlice, PlotError, TmpImage, FAMILY};
use crate::grid::Grid;
use plotters::prelude::*;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// Most frames [`animate_gif`] draws: 2000 frames of the default scene are about 2 minutes of
/// animation at [`ANIMATION_FRAME_MS`], and far more than a reader looks at.
pub const MAX_ANIMATION_FRAMES: usize = 2000;

/// Time each frame of an animation is shown \[ms\] (GIF delays are in hundredths of a second).
pub const ANIMATION_FRAME_MS: u32 = 100;

/// One frame of an animation: the fields at time `t` \[s\], each in grid order
/// (`grid.cells()` values, cell `grid.index(i, j, k)`).
#[derive(Clone, Debug, PartialEq)]
pub struct AnimFrame {
    pub t: f64,
    /// Gas porosity (void fraction).
    pub porosity: Vec<f64>,
    /// Gas temperature \[K\].
    pub t_gas: Vec<f64>,
}

/// Write `frames` as an animated GIF at `path`: for each frame the x-z slice at depth cell
/// `slice_j` of the porosity and of the gas temperature side by side, each with a colour bar,
/// the frame's time in the title. Each field has ONE colour scale for all frames (its min and
/// max over every frame's finite values), so the animation shows the bubble cool rather than
/// each frame's contrast; a value that is not finite is drawn light grey. Each frame is shown
/// [`ANIMATION_FRAME_MS`]; the animation loops.
///
/// The file is drawn into a temporary file beside `path` and renamed into place once complete
/// (a failure leaves no partial file, and any earlier file at `path` stays as it was).
/// Refused, before anything is drawn: no frames, more than [`MAX_ANIMATION_FRAMES`], a field
/// whose length is not `grid.cells()`, a time that is not finite, or `slice_j` outside the
/// grid. Errors are one line naming the file and what was wrong.
pub fn animate_gif(
    path: &Path,
    grid: &Grid,
    frames: &[AnimFrame],
    slice_j: usize,
) -> Result<(), String> {
    let file = path.display();
    if frames.is_empty() || frames.len() > MAX_ANIMATION_FRAMES {
        return Err(format!(
            "{file}: an animation needs 1 to {MAX_ANIMATION_FRAMES} frames, got {}",
            frames.len()
        ));
    }
    let ny = grid.n[1];
    if slice_j >= ny {
        return Err(format!(
            "{file}: depth slice j = {slice_j} is outside the grid (ny = {ny})"
        ));
    }
    let cells = grid.cells();
    for (n, f) in frames.iter().enumerate() {
        for (name, field) in [("porosity", &f.porosity), ("t_gas", &f.t_gas)] {
            if field.len() != cells {
                return Err(format!(
                    "{file}: frame {n} (t = {}): {name} has {} values, the grid {cells} cells",
                    f.t,
                    field.len()
                ));
            }
        }
        if !f.t.is_finite() {
            return Err(format!("{file}: frame {n}: time {} is not finite", f.t));
        }
    }
    draw(path, grid, frames, slice_j).map_err(|e| e.to_string())
}

fn draw(path: &Path, grid: &Grid, frames: &[AnimFrame], j: usize) -> Result<(), PlotError> {
    ensure_font()?;
    let slice = DepthSlice::Index(j);
    let planes: Vec<[Vec<f64>; 2]> = frames
        .iter()
        .map(|f| {
            [
                xz_plane(grid, &f.porosity, slice),
                xz_plane(grid, &f.t_gas, slice),
            ]
        })
        .collect();
    // One scale per field over all frames, from the finite values only.
    let range = |m: usize| {
        let finite: Vec<f64> = planes
            .iter()
            .flat_map(|p| p[m].iter().copied())
            .filter(|v| v.is_finite())
            .collect();
        colour_range(None, &[&finite])
    };
    let ranges = [range(0), range(1)];
    let captions = ["porosity", "gas temperature [K]"];
    let pw = panel_width(grid);
    let size = (2 * (pw + BAR_W), PANEL_H + TITLE_H);
    let gif = TmpImage::with_ext(path, "tmp.gif");
    {
        // Declared after `gif`, so on an early return the backend (which writes on drop) is
        // dropped first and the guard then removes the temporary file.
        let root = BitMapBackend::gif(&gif.tmp, size, ANIMATION_FRAME_MS)
            .map_err(|e| crate::plot::draw_err(path)(Box::new(e)))?
            .into_drawing_area();
        for (f, p) in frames.iter().zip(&planes) {
            tryd!(path, root.fill(&WHITE));
            let title = format!("t = {:.4} s (x-z slice at j = {j})", f.t);
            let body = tryd!(path, root.titled(&title, (FAMILY, 22)));
            let cols = body.split_evenly((1, 2));
            for (m, area) in cols.iter().enumerate() {
                let (panel, bar) = area.split_horizontally(pw);
                draw_panel(path, &panel, grid, &p[m], ranges[m], captions[m], None)?;
                draw_colour_bar(path, &bar, ranges[m])?;
            }
            tryd!(path, root.present());
        }
        // Dropping the backend finishes the GIF (its trailer), with no error reported.
    }
    // So check that the trailer is there: a full disk must not pass as a complete animation.
    let complete = std::fs::File::open(&gif.tmp).and_then(|mut f| {
        f.seek(SeekFrom::End(-1))?;
        let mut last = [0u8];
        f.read_exact(&mut last)?;
        Ok(last[0] == 0x3B)
    });
    if !matches!(complete, Ok(true)) {
        return Err(PlotError::Draw {
            path: path.display().to_string(),
            msg: "the GIF was not finished (no trailer written)".into(),
        });
    }
    gif.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The number of image descriptors of a GIF, walking its block structure (header, screen
    /// descriptor, colour tables, extensions, images) to the trailer.
    fn gif_images(b: &[u8]) -> usize {
        assert_eq!(&b[..6], b"GIF89a");
        let table = |flags: u8| {
            if flags & 0x80 != 0 {
                3 << ((flags & 7) + 1)
            } else {
                0
            }
        };
        let skip_sub_blocks = |mut at: usize| {
            while b[at] != 0 {
                at += b[at] as usize + 1;
            }
            at + 1
        };
        let mut at = 13 + table(b[10]);
        let mut images = 0;
        loop {
            match b[at] {
                0x21 => at = skip_sub_blocks(at + 2),
                0x2C => {
                    images += 1;
                    // 10-byte descriptor, local colour table, LZW code size, data sub-blocks.
                    at = skip_sub_blocks(at + 10 + table(b[at + 9]) + 1);
                }
                0x3B => return images,
                x => panic!("unexpected GIF block 0x{x:02x} at byte {at}"),
            }
        }
    }

    fn frames(grid: &Grid, n: usize) -> Vec<AnimFrame> {
        (0..n)
            .map(|m| {
                let zc = 0.02 + 0.03 * m as f64;
                let (porosity, t_gas) = (0..grid.cells())
                    .map(|c| {
                        let (i, j, k) = grid.ijk(c);
                        let p = grid.centre(i, j, k);
                        let r = ((p[0] - 0.03).powi(2) + (p[2] - zc).powi(2)).sqrt();
                        let inside = (1.0 - r / 0.015).max(0.0);
                        (0.4 + 0.6 * inside, 300.0 + 600.0 * inside / (1 + m) as f64)
                    })
                    .unzip();
                AnimFrame {
                    t: 0.01 * m as f64,
                    porosity,
                    t_gas,
                }
            })
            .collect()
    }

    #[test]
    fn three_frames_make_an_animated_gif() {
        let grid = Grid::new([6, 2, 10], [0.06, 0.01, 0.1]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bubble.gif");
        animate_gif(&path, &grid, &frames(&grid, 3), 1).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"GIF89a"));
        assert_eq!(gif_images(&bytes), 3, "one image per frame");
        // Nothing else is left in the folder (the temporary file was renamed).
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["bubble.gif"]);
    }

    #[test]
    fn bad_frame_lists_are_refused_naming_the_count() {
        let grid = Grid::new([6, 2, 10], [0.06, 0.01, 0.1]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.gif");
        let e = animate_gif(&path, &grid, &[], 0).unwrap_err();
        assert!(e.contains("got 0"), "{e}");
        let many = vec![
            AnimFrame {
                t: 0.0,
                porosity: vec![],
                t_gas: vec![],
            };
            MAX_ANIMATION_FRAMES + 1
        ];
        let e = animate_gif(&path, &grid, &many, 0).unwrap_err();
        assert!(e.contains("got 2001"), "{e}");
        let mut short = frames(&grid, 2);
        short[1].t_gas.pop();
        let e = animate_gif(&path, &grid, &short, 0).unwrap_err();
        assert!(e.contains("frame 1") && e.contains("t_gas"), "{e}");
        let e = animate_gif(&path, &grid, &frames(&grid, 1), 2).unwrap_err();
        assert!(e.contains("j = 2"), "{e}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
    }
}
