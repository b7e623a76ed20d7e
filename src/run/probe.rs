//! What a run reads from its units each output step (the scalars, the bubble, the fields of
//! a frame) and the outputs written at its end (plots, summary.json).

use super::series::{csv_header, csv_line};
use super::*;
use crate::interface::{DemToGas, GasToDem};

/// Reads the scalars and fields the run records.
pub(super) struct Probe {
    pub(super) grid: Grid,
    pub(super) nozzle: [f64; 2],
    pub(super) scalars: Vec<(usize, String, u32)>,
    pub(super) porosity: Option<(usize, Vec<u32>)>,
    pub(super) t_gas: Option<(usize, Vec<u32>)>,
    pub(super) heat_source: Option<(usize, Vec<u32>)>,
    pub(super) heat_coeff: Option<(usize, Vec<u32>)>,
    pub(super) u_x: Option<(usize, Vec<u32>)>,
    pub(super) u_z: Option<(usize, Vec<u32>)>,
}

impl Probe {
    pub(super) fn new(sys: &System, grid: Grid, nozzle: [f64; 2]) -> Result<Probe, RunError> {
        let mut scalars = Vec::new();
        for (ui, u) in sys.units.iter().enumerate() {
            for (name, b) in real_blocks(u.description()) {
                if b.len == 1 && b.causality == modeldescription::Causality::Output {
                    scalars.push((ui, format!("{}.{}", u.name(), name), b.first_vr));
                }
            }
        }
        let find = |name: &str| {
            sys.units.iter().enumerate().find_map(|(ui, u)| {
                let b = real_blocks(u.description()).get(name)?.clone();
                (b.causality == modeldescription::Causality::Output)
                    .then(|| (ui, block_vrs(u.as_ref(), name).unwrap_or_default()))
            })
        };
        Ok(Probe {
            grid,
            nozzle,
            scalars,
            porosity: find(DemToGas::Porosity.name()),
            t_gas: find(GasToDem::TGas.name()),
            heat_source: find(DemToGas::HeatSource.name()),
            heat_coeff: find(DemToGas::HeatCoeff.name()),
            u_x: find(GasToDem::UGasX.name()),
            u_z: find(GasToDem::UGasZ.name()),
        })
    }
    pub(super) fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = self.scalars.iter().map(|s| s.1.clone()).collect();
        c.extend(crate::report::BUBBLE_COLUMNS.iter().map(|s| s.to_string()));
        c
    }
    pub(super) fn read(
        sys: &mut System,
        what: &Option<(usize, Vec<u32>)>,
    ) -> Result<Vec<f64>, RunError> {
        match what {
            Some((u, vrs)) => {
                let mut v = vec![0.0; vrs.len()];
                sys.units[*u]
                    .get_real(vrs, &mut v)
                    .map_err(MasterError::from)?;
                Ok(v)
            }
            None => Ok(Vec::new()),
        }
    }
    pub(super) fn frame(&self, sys: &mut System, t: f64) -> Result<Frame, RunError> {
        let porosity = Self::read(sys, &self.porosity)?;
        let t_gas = Self::read(sys, &self.t_gas)?;
        let hs = Self::read(sys, &self.heat_source)?;
        let hc = Self::read(sys, &self.heat_coeff)?;
        let t_solid = hs
            .iter()
            .zip(&hc)
            .map(|(s, c)| if *c > 0.0 { s / c } else { f64::NAN })
            .collect();
        Ok(Frame {
            t,
            porosity,
            t_gas,
            t_solid,
            u_x: Self::read(sys, &self.u_x)?,
            u_z: Self::read(sys, &self.u_z)?,
        })
    }
    pub(super) fn row(&mut self, sys: &mut System, t: f64) -> Result<Row, RunError> {
        let mut values = Vec::with_capacity(self.scalars.len() + 8);
        for (u, _, vr) in &self.scalars {
            let mut v = [0.0];
            sys.units[*u]
                .get_real(&[*vr], &mut v)
                .map_err(MasterError::from)?;
            values.push(v[0]);
        }
        let f = self.frame(sys, t)?;
        values.extend(crate::report::bubble_values(
            &self.grid,
            &f.porosity,
            &f.t_gas,
            self.nozzle,
        ));
        Ok(Row { t, values })
    }
}

/// Write series.csv (unless it is already on disk row by row), summary.json and the plots.
/// Each file that fails is named, and the others are still written.
pub fn write_outputs(
    scene: &Scene,
    out: &Path,
    rec: &Record,
    opts: &RunOptions,
) -> Result<(), RunError> {
    // Every file is written to a temporary name beside it and renamed (a reader sees the old
    // file or the whole new one, never half of one); summary.json goes last and lists every
    // file that could not be written.
    let mut failed = Vec::new();
    if !rec.series_on_disk {
        let mut csv = csv_header(&rec.columns);
        for r in &rec.rows {
            csv.push_str(&csv_line(r));
        }
        let f = out.join("series.csv");
        if let Err(e) = crate::report::write_atomic(&f, csv.as_bytes()) {
            failed.push(match &rec.series_failure {
                Some(first) => format!("{e} (appending had failed: {first})"),
                None => e,
            });
        }
    }
    if !opts.no_output {
        if let Err(e) = crate::report::plots(scene, rec, out) {
            failed.push(e);
        }
        if !rec.animation.is_empty() {
            let frames: Vec<crate::plot::AnimFrame> = rec
                .animation
                .iter()
                .map(|f| crate::plot::AnimFrame {
                    t: f.t,
                    porosity: f.porosity.clone(),
                    t_gas: f.t_gas.clone(),
                })
                .collect();
            let grid = scene.domain.grid();
            let path = out.join("animation.gif");
            if let Err(e) = crate::plot::animate_gif(&path, &grid, &frames, grid.n[1] / 2) {
                failed.push(e);
            }
        }
    }
    let mut write_failures = rec.write_failures.clone();
    write_failures.extend(failed.iter().cloned());
    let mut summary = crate::report::summary(scene, rec);
    summary["run"] = serde_json::json!({
        "macro_steps_done": rec.steps,
        "macro_steps_planned": macro_steps(scene.time.t_end, scene.macro_step()),
        "resumed_from_step": rec.resumed_from_step,
        "invocations": rec.invocations,
        "checkpoints_written": rec.checkpoints_written,
        "interrupted_by": rec.interrupted,
        "write_failures": write_failures,
        "cpu_seconds": rec.cpu_seconds,
    });
    summary["stages"] = rec
        .stages
        .entries()
        .into_iter()
        .map(|(name, sec, calls)| {
            (
                name.to_string(),
                serde_json::json!({"seconds": sec, "calls": calls}),
            )
        })
        .collect::<serde_json::Map<_, _>>()
        .into();
    if let Some(r) = crate::export::preparation_report(scene) {
        summary["preparation"] = serde_json::json!({
            "criterion": r.criterion,
            "time_s": r.time_s,
            "wall_seconds": r.wall_seconds,
            "bed_height_m": r.bed_height_m,
            "bed_porosity": r.bed_porosity,
            "pressure_drop_pa": r.pressure_drop_pa,
            "bed_weight_pa": r.weight_pa,
            "pressure_drop_over_weight": r.pressure_drop_pa / r.weight_pa,
            "ergun_pa": r.ergun_pa,
            "u_bg_m_s": r.u_bg,
            "u_mf_wen_yu_m_s": r.u_mf_wen_yu,
        });
    }
    let f = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    if let Err(e) = crate::report::write_atomic(&f, text.as_bytes()) {
        failed.push(e);
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(RunError::Io(format!(
            "could not write: {}",
            failed.join("; ")
        )))
    }
}
