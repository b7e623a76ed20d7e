//! The stepping loop of a run: units connected and initialised, a fresh start or a resume,
//! macro steps with their rows, frames and checkpoints, and the end.

use super::probe::Probe;
use super::series::{Progress, Series};
use super::*;

/// Run `units` (gas and DEM, FMUs or in process) over `scene`, writing into `out`: the
/// stages of a run, in order.
pub fn run_units(
    scene: &Scene,
    units: Vec<Box<dyn CoSimUnit>>,
    out: &Path,
    opts: &RunOptions,
) -> Result<Record, RunError> {
    let scene = effective_scene(scene, opts)?;
    let mut sys = connect(units)?;
    set_output_parameters(&mut sys, &scene, out, opts)?;
    initialize(&mut sys, &scene)?;
    let mut scheme = scheme_from_name(&scene.coupling.scheme, &sys.units, &scene.coupling)?;
    let clock = Clock::of(&scene);
    let mut probe = Probe::new(
        &sys,
        scene.domain.grid(),
        crate::report::nozzle_exit(&scene),
    )?;
    let mut run = start_or_resume(&scene, &mut sys, &clock, &mut probe, out, opts)?;
    step_to_the_end(
        &scene,
        &mut sys,
        scheme.as_mut(),
        &clock,
        &mut probe,
        &mut run,
        out,
        opts,
    )?;
    finish(&scene, &mut sys, &clock, &mut probe, run, out, opts)
}

/// The units wrapped in the master's stage timers and connected by field name.
fn connect(units: Vec<Box<dyn CoSimUnit>>) -> Result<System, RunError> {
    let units = crate::timed::Timed::all(units, |u| match u.name() {
        "gas" => Stage::GasUnitStep,
        "dem" => Stage::DemUnitStep,
        _ => Stage::OtherUnitStep,
    });
    Ok(System {
        links: Connections::by_name(&units)?,
        units,
    })
}

/// The output folder and snapshot interval, to every unit that has them.
fn set_output_parameters(
    sys: &mut System,
    scene: &Scene,
    out: &Path,
    opts: &RunOptions,
) -> Result<(), RunError> {
    if opts.no_output {
        return Ok(());
    }
    let vtk_dir = out.join("vtk");
    for u in sys.units.iter_mut() {
        let md = u.description().clone();
        if let Some(vr) = vr_of(&md, "output_dir", BaseType::String) {
            u.set_string(vr, &vtk_dir.display().to_string())?;
        }
        if let Some(vr) = vr_of(&md, "vtk_interval", BaseType::Real) {
            u.set_real(&[vr], &[scene.output.vtk_interval])?;
        }
    }
    Ok(())
}

/// Every unit set up and initialised; units that share a gas property (viscosity,
/// conductivity, cp) must agree on it.
fn initialize(sys: &mut System, scene: &Scene) -> Result<(), RunError> {
    for u in sys.units.iter_mut() {
        u.setup(0.0, Some(scene.time.t_end))?;
        u.enter_init()?;
        u.exit_init()?;
    }
    crate::shared::check_shared(&mut sys.units).map_err(RunError::Io)
}

/// When each macro step ends. Time at the end of macro step n: n h; when t_end is not a whole
/// multiple of h the last step is shortened to end at t_end (never a step past the stopTime
/// given to the units). Every other step is exactly h (not a difference of two times, which
/// can differ from h in the last bits and with it the DEM's exponential heat coefficients).
struct Clock {
    h: f64,
    n_steps: usize,
    t_end: f64,
    shortened: bool,
    /// Macro steps per series row.
    series_every: usize,
}

impl Clock {
    fn of(scene: &Scene) -> Clock {
        let h = scene.macro_step();
        let t_end = scene.time.t_end;
        let n_steps = macro_steps(t_end, h);
        Clock {
            h,
            n_steps,
            t_end,
            shortened: (n_steps as f64 * h - t_end).abs() > 1e-9 * h,
            series_every: ((scene.output.series_interval / h).round() as usize).max(1),
        }
    }
    /// Time at the end of macro step `n`.
    fn at(&self, n: usize) -> f64 {
        checkpoint_time(n, self.h, self.t_end)
    }
    /// The length of macro step `n` (from `at(n)`).
    fn step(&self, n: usize) -> f64 {
        if self.shortened && n + 1 == self.n_steps {
            self.t_end - self.at(n)
        } else {
            self.h
        }
    }
}

/// A run between its start (or resume) and its end: what it has recorded and where it writes.
struct Stepping {
    rec: Record,
    series: Series,
    /// The first macro step of this invocation (0, or the resumed checkpoint's).
    n_first: usize,
    ck: Checkpointer,
    stages0: crate::stages::Times,
}

impl Stepping {
    /// Wall and CPU time so far, over every invocation.
    fn clock_in(&mut self) {
        self.rec.wall_seconds = self.ck.elapsed.wall();
        self.rec.cpu_seconds = self.ck.elapsed.cpu();
    }
    /// The record with the series' state, ready for [`write_outputs`].
    fn close_series(&mut self) {
        self.rec.series_on_disk = self.series.ok();
        self.rec.series_failure = self.series.failed.clone();
    }
}

/// A fresh start (the first row, checkpoints of an earlier run here removed, checkpoint 0)
/// or a resume from the newest checkpoint whose rows `series.csv` still holds.
fn start_or_resume(
    scene: &Scene,
    sys: &mut System,
    clock: &Clock,
    probe: &mut Probe,
    out: &Path,
    opts: &RunOptions,
) -> Result<Stepping, RunError> {
    let ck_root = out.join(crate::checkpoint::DIR);
    let mut rec = Record {
        columns: probe.columns(),
        ..Record::default()
    };
    let series_path = out.join("series.csv");
    let mut n_first = 0;
    let mut master0 = crate::checkpoint::MasterState::default();
    let mut series = None;
    if opts.resume.is_some() {
        if let Some((n, master, w)) =
            resume(scene, sys, clock, &ck_root, &series_path, out, &mut rec)?
        {
            n_first = n;
            series = Some(w);
            master0 = master;
        }
    } else {
        // A fresh run: checkpoints of an earlier run in this folder are no longer its own.
        let _ = std::fs::remove_dir_all(&ck_root);
    }
    let series = match series {
        Some(s) => s,
        None => {
            let first = probe.row(sys, 0.0)?;
            rec.rows.push(first.clone());
            Series::create(&series_path, &rec.columns, &first)
        }
    };
    rec.invocations = master0.invocations + 1;
    let stages0 = crate::stages::Times::now();
    let mut run = Stepping {
        rec,
        series,
        n_first,
        ck: Checkpointer {
            root: ck_root,
            enabled: !opts.no_checkpoints,
            elapsed: Elapsed {
                wall0: master0.wall_seconds,
                cpu0: master0.cpu_seconds,
                start: std::time::Instant::now(),
                process_cpu0: cpu_seconds(),
            },
        },
        stages0,
    };
    if opts.resume.is_none() {
        run.ck.write(scene, clock.h, sys, &mut run.rec, 0);
    }
    Ok(run)
}

/// The resume: the newest checkpoint whose rows `series.csv` holds, restored into the units,
/// its rows and frames into `rec`; None when the folder has neither series nor checkpoints.
#[allow(clippy::type_complexity)]
fn resume(
    scene: &Scene,
    sys: &mut System,
    clock: &Clock,
    ck_root: &Path,
    series_path: &Path,
    out: &Path,
    rec: &mut Record,
) -> Result<Option<(usize, crate::checkpoint::MasterState, Series)>, RunError> {
    let has_checkpoints = !crate::checkpoint::list(ck_root).is_empty();
    let on_disk = match (series_path.exists(), has_checkpoints) {
        (true, false) => return Err(no_checkpoint(out)),
        (true, true) => Some(Series::read(series_path, &rec.columns)?),
        (false, true) => {
            return Err(RunError::Io(format!(
                "{}: missing (a resume needs the series of the run it continues; to start \
                 over, give another --out or remove the folder)",
                series_path.display()
            )))
        }
        (false, false) => None,
    };
    // A checkpoint is used only if series.csv holds every row written by its step, so a
    // resume never drops rows (it falls back to an older checkpoint, or refuses).
    let rows_ok = |m: &crate::checkpoint::MasterState| -> Result<(), String> {
        let Some(rows) = &on_disk else { return Ok(()) };
        let want = rows_written_by(m.step as usize, clock.n_steps, clock.series_every);
        for (i, &k) in want.iter().enumerate() {
            let tk = clock.at(k);
            match rows.get(i) {
                Some((r, _)) if r.t.to_bits() == tk.to_bits() => {}
                got => {
                    return Err(format!(
                        "{}: row {} is {}, the run wrote t = {tk} s there by its checkpoint \
                         at step {} (t = {} s): rows are missing (the file was cut, edited \
                         or a write failed); resuming from it would lose them",
                        series_path.display(),
                        i + 1,
                        got.map_or("missing".to_string(), |(r, _)| format!("t = {} s", r.t)),
                        m.step,
                        m.time
                    ))
                }
            }
        }
        Ok(())
    };
    let Some((n, master)) = resume_units(scene, sys, ck_root, clock.h, &rows_ok)? else {
        return Ok(None);
    };
    let rows = on_disk.unwrap_or_default();
    let keep = rows_written_by(n, clock.n_steps, clock.series_every).len();
    // (rows_ok made sure series.csv holds them.)
    let end = rows
        .get(keep - 1)
        .map(|r| r.1)
        .ok_or_else(|| RunError::Io(format!("{}: rows are missing", series_path.display())))?;
    let w = Series::append_at(series_path, end)?;
    rec.rows = rows.into_iter().take(keep).map(|r| r.0).collect();
    rec.frames = master.frames.clone();
    rec.coupling_iterations = master
        .coupling_iterations
        .iter()
        .map(|&k| k as usize)
        .collect();
    rec.resumed_from_step = Some(n);
    Ok(Some((n, master, w)))
}

/// The macro steps from `run.n_first` to the end: each advanced by the scheme, then its row,
/// frames, a signal's stop with a final checkpoint, a timed checkpoint and the progress line.
#[allow(clippy::too_many_arguments)]
fn step_to_the_end(
    scene: &Scene,
    sys: &mut System,
    scheme: &mut dyn crate::master::Scheme,
    clock: &Clock,
    probe: &mut Probe,
    run: &mut Stepping,
    out: &Path,
    opts: &RunOptions,
) -> Result<(), RunError> {
    let (h, n_steps) = (clock.h, clock.n_steps);
    let bar = progress_bar(opts, run.n_first, n_steps);
    let mut progress = Progress::new(
        &opts.quiet,
        particle_count(sys),
        scene.time.dem_substeps as f64 * (h / scene.time.dt_fluid).round(),
        run.n_first,
        n_steps,
    );
    let mut snapshot_times: Vec<f64> = scene.output.snapshot_times.clone();
    snapshot_times.sort_by(f64::total_cmp);
    // Snapshots a resumed run already has.
    snapshot_times.retain(|&ts| ts > clock.at(run.n_first) + 0.5 * h);
    let interval = opts.interval(scene);
    let anim_every = opts.animate.then(|| {
        let every = clock.t_end / super::ANIMATION_FRAMES;
        ((every / h).round() as usize).max(clock.series_every)
    });
    if anim_every.is_some() {
        run.rec
            .animation
            .push(probe.frame(sys, clock.at(run.n_first))?);
    }
    let mut last_ck = std::time::Instant::now();
    let _poll = crate::interrupt::PollGuard::new();
    for n in run.n_first..n_steps {
        let t = clock.at(n);
        match scheme.advance(sys, t, clock.step(n)) {
            Ok(r) => run.rec.coupling_iterations.push(r.iterations),
            Err(e) => {
                bar.abandon();
                return Err(stopped(scene, clock, run, t, e, out, opts));
            }
        }
        let t1 = clock.at(n + 1);
        run.rec.steps = n + 1;
        if (n + 1) % clock.series_every == 0 || n + 1 == n_steps {
            let row = probe.row(sys, t1)?;
            crate::stages::time(Stage::Output, || run.series.push(&row));
            run.rec.rows.push(row);
        }
        if anim_every.is_some_and(|k| (n + 1) % k == 0 || n + 1 == n_steps) {
            let f = crate::stages::time(Stage::Output, || probe.frame(sys, t1))?;
            run.rec.animation.push(f);
        }
        while let Some(&ts) = snapshot_times.first() {
            if t1 + 0.5 * h >= ts {
                run.rec.frames.push(probe.frame(sys, t1)?);
                snapshot_times.remove(0);
            } else {
                break;
            }
        }
        if let Some(sig) = crate::interrupt::requested() {
            bar.abandon();
            run.rec.interrupted = Some(crate::interrupt::name(sig).to_string());
            run.ck.write(scene, h, sys, &mut run.rec, n + 1);
            run.clock_in();
            run.close_series();
            let written = write_outputs(scene, out, &run.rec, opts);
            return Err(RunError::Interrupted {
                signal: sig,
                time: t1,
                out: out.display().to_string(),
                outputs: written.err().map(|e| e.to_string()),
            });
        }
        if n + 1 < n_steps && last_ck.elapsed().as_secs_f64() >= interval {
            run.ck.write(scene, h, sys, &mut run.rec, n + 1);
            last_ck = std::time::Instant::now();
        }
        if n % 50 == 0 {
            bar.set_position(n as u64);
            bar.set_message(format!("{t1:.4} s"));
        }
        crate::stages::time(Stage::Output, || progress.tick(n + 1, t1));
    }
    bar.finish_and_clear();
    Ok(())
}

/// The progress bar (hidden when quiet).
fn progress_bar(opts: &RunOptions, n_first: usize, n_steps: usize) -> indicatif::ProgressBar {
    if opts.quiet {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(n_steps as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps, t = {msg} (ETA {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b.set_position(n_first as u64);
    b.reset_eta();
    b
}

/// A unit failed at `t`: what the run has is written, and the error says where to resume.
fn stopped(
    scene: &Scene,
    clock: &Clock,
    run: &mut Stepping,
    t: f64,
    e: MasterError,
    out: &Path,
    opts: &RunOptions,
) -> RunError {
    run.clock_in();
    run.close_series();
    let _ = write_outputs(scene, out, &run.rec, opts);
    let newest = crate::checkpoint::list(&run.ck.root)
        .into_iter()
        .max()
        .map(|(k, _)| clock.at(k as usize));
    RunError::Stopped {
        time: t,
        out: out.display().to_string(),
        source: e,
        resume: match newest {
            Some(tc) => format!(
                "resume from the checkpoint at t = {tc} s with `--resume {}`",
                out.display()
            ),
            None => "no checkpoint was written".into(),
        },
    }
}

/// The end: the last checkpoint, the times, the last exchanged fields, the units terminated
/// and the outputs written.
fn finish(
    scene: &Scene,
    sys: &mut System,
    clock: &Clock,
    probe: &mut Probe,
    mut run: Stepping,
    out: &Path,
    opts: &RunOptions,
) -> Result<Record, RunError> {
    run.ck
        .write(scene, clock.h, sys, &mut run.rec, clock.n_steps);
    run.clock_in();
    run.rec.stages = crate::stages::Times::since(&run.stages0);
    run.rec.last = Some(probe.frame(sys, clock.at(clock.n_steps))?);
    for u in sys.units.iter_mut() {
        u.terminate()?;
    }
    run.close_series();
    let rec = run.rec;
    write_outputs(scene, out, &rec, opts)?;
    if !rec.write_failures.is_empty() {
        return Err(RunError::Io(format!(
            "the run finished, but some files could not be written: {}",
            rec.write_failures.join("; ")
        )));
    }
    Ok(rec)
}

/// The particle count a unit reports (`n_particles`, Integer or Real), for progress figures.
fn particle_count(sys: &mut System) -> Option<f64> {
    for u in sys.units.iter_mut() {
        let md = u.description().clone();
        if let Some(vr) = vr_of(&md, "n_particles", BaseType::Integer) {
            let mut v = [0i32];
            if u.get_integer(&[vr], &mut v).is_ok() {
                return Some(v[0] as f64);
            }
        }
        if let Some(vr) = vr_of(&md, "n_particles", BaseType::Real) {
            let mut v = [0.0];
            if u.get_real(&[vr], &mut v).is_ok() {
                return Some(v[0]);
            }
        }
    }
    None
}

/// Load the newest valid checkpoint under `root` into the units and links; returns its macro
/// step and master state, or None when there is no checkpoint at all (the run starts over).
/// Checkpoints that fail a check are named and skipped; if every one fails, that is an error
/// (the folder holds another run, which a fresh start would overwrite).
fn resume_units(
    scene: &Scene,
    sys: &mut System,
    root: &Path,
    h: f64,
    accept: &dyn Fn(&crate::checkpoint::MasterState) -> Result<(), String>,
) -> Result<Option<(usize, crate::checkpoint::MasterState)>, RunError> {
    let names: Vec<String> = sys.units.iter().map(|u| u.name().to_string()).collect();
    let names: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let mut all = crate::checkpoint::list(root);
    if all.is_empty() {
        eprintln!(
            "hotbed: no checkpoint in {}: the run starts from t = 0",
            root.display()
        );
        return Ok(None);
    }
    all.sort();
    let mut refused = Vec::new();
    for (_, dir) in all.iter().rev() {
        let tried = crate::checkpoint::read(dir, scene, h, &names)
            .and_then(|l| accept(&l.master).map(|_| l))
            .and_then(|l| crate::checkpoint::restore(sys, &l).map(|_| l));
        match tried {
            Ok(l) => {
                for r in &refused {
                    eprintln!("hotbed: checkpoint refused: {r}");
                }
                eprintln!(
                    "hotbed: resuming from {} (t = {} s)",
                    l.dir.display(),
                    l.master.time
                );
                return Ok(Some((l.master.step as usize, l.master)));
            }
            Err(e) => refused.push(e),
        }
    }
    Err(RunError::Io(format!(
        "no usable checkpoint in {}: {}; nothing was changed: restore what is missing to \
         continue this run, or start over in another --out",
        root.display(),
        refused.join("; ")
    )))
}

/// Wall and CPU time of a run over all its invocations: what the earlier ones took (from the
/// resumed checkpoint) plus this one's so far.
struct Elapsed {
    wall0: f64,
    cpu0: f64,
    start: std::time::Instant,
    /// This process's CPU time when the stepping began.
    process_cpu0: f64,
}

impl Elapsed {
    fn wall(&self) -> f64 {
        self.wall0 + self.start.elapsed().as_secs_f64()
    }
    fn cpu(&self) -> f64 {
        self.cpu0 + cpu_seconds() - self.process_cpu0
    }
}

/// Writes checkpoints for the run loop; a failure is reported and counted, and the run goes on.
struct Checkpointer {
    root: PathBuf,
    enabled: bool,
    elapsed: Elapsed,
}

impl Checkpointer {
    fn write(&mut self, scene: &Scene, h: f64, sys: &mut System, rec: &mut Record, step: usize) {
        if self.enabled {
            crate::stages::time(Stage::Checkpoint, || {
                self.write_now(scene, h, sys, rec, step)
            });
        }
    }

    fn write_now(
        &mut self,
        scene: &Scene,
        h: f64,
        sys: &mut System,
        rec: &mut Record,
        step: usize,
    ) {
        let states = crate::checkpoint::unit_states(sys);
        let result = states.map_err(|e| e.to_string()).and_then(|units| {
            let master = crate::checkpoint::MasterState {
                step: step as u64,
                time: checkpoint_time(step, h, scene.time.t_end),
                links: crate::checkpoint::link_states(&sys.links),
                frames: rec.frames.clone(),
                coupling_iterations: rec.coupling_iterations.iter().map(|&k| k as u32).collect(),
                wall_seconds: self.elapsed.wall(),
                cpu_seconds: self.elapsed.cpu(),
                invocations: rec.invocations,
            };
            crate::checkpoint::write(&self.root, scene, h, &units, &master)
        });
        match result {
            Ok(_) => rec.checkpoints_written += 1,
            Err(e) => {
                eprintln!("hotbed: warning: checkpoint at step {step} not written: {e}");
                rec.write_failures
                    .push(format!("checkpoint at step {step}: {e}"));
            }
        }
    }
}
