//! The `hotbed` command-line program.

use clap::{Parser, Subcommand};
use hotbed::run::RunOptions;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "hotbed",
    version,
    about = "CFD-DEM heat transfer in fluidised beds, as FMI 2.0 co-simulation units"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene end to end through both FMUs (default: the embedded default scene).
    Run {
        /// A preset name (default, scene_a, scene_b_d2_t700_f17.55, ...) or a scene TOML file.
        scene: Option<String>,
        /// Coupling scheme: jacobi, gauss_seidel_dem_first, gauss_seidel_gas_first, iterative.
        #[arg(long)]
        scheme: Option<String>,
        /// Macro (communication) step [s], a whole multiple of the fluid step.
        #[arg(long)]
        macro_step: Option<f64>,
        /// End time [s] (overrides the scene).
        #[arg(long)]
        t_end: Option<f64>,
        /// Output folder (overrides the scene).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Couple the Rust units directly, without the FMI boundary.
        #[arg(long)]
        in_process: bool,
        /// Extrapolate coupling inputs linearly.
        #[arg(long)]
        extrapolate: bool,
        /// Continue the stopped or killed run whose output folder this is (e.g. out/default)
        /// from its newest valid checkpoint; series.csv is cut to that time and appended.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Wall time between checkpoints [s] (overrides the scene's output.checkpoint_interval);
        /// a unit as in scene files: `600`, `1s`, `"10 min"`.
        #[arg(long, value_parser = hotbed::units::parse_time_arg)]
        checkpoint_interval: Option<f64>,
        /// Also write animation.gif: porosity and gas temperature side by side, one colour
        /// scale per field, a frame every 1/100 of the run (at least every series row).
        #[arg(long)]
        animate: bool,
    },
    /// Write a scene's two FMUs (hotbed_gas.fmu, hotbed_dem.fmu).
    Export {
        scene: String,
        #[arg(long, default_value = "fmus")]
        out: PathBuf,
        /// Also write SCENE.ssp (SSP 1.0: both FMUs, every connection, the parameters).
        #[arg(long)]
        ssp: bool,
    },
    /// Co-simulate any FMI 2.0 co-simulation FMUs described by a system file (.toml) or an
    /// SSP 1.0 package (.ssp) (see `hotbed::cosim`).
    Cosim {
        system: PathBuf,
        #[arg(long, default_value = "out/cosim")]
        out: PathBuf,
        /// Override the system file's scheme.
        #[arg(long)]
        scheme: Option<String>,
    },
    /// Run many scenes one after another, resumable: `table4` (the seed's Table 4 matrix of
    /// Scene B presets) or `scenes --scenes a.toml,b.toml`. Started again, it skips finished runs
    /// and resumes a stopped one from its newest checkpoint. `--slurm` writes it as SLURM jobs.
    Campaign {
        /// `table4`, `scenes`, or a campaign folder (its plan/ names the runs: `--status`,
        /// `--task N`, or the runs left).
        what: String,
        /// Particle sizes [mm] (table4).
        #[arg(long, value_delimiter = ',', default_value = "3,2,1")]
        sizes: Vec<u32>,
        /// Nozzle mass fluxes [kg/(m2 s)] (table4).
        #[arg(long, value_delimiter = ',', default_value = "17.55,11.7")]
        fluxes: Vec<f64>,
        /// Injection temperatures [K] (table4).
        #[arg(long, value_delimiter = ',', default_value = "900,700,500,300")]
        temperatures: Vec<u32>,
        /// Filled bed heights [m] (table4): 0.3 is the presets' (the seed prints none); others
        /// are the fill-height sensitivity, runs named `..._h<height>`.
        #[arg(long, value_delimiter = ',', default_value = "0.3")]
        fill_heights: Vec<f64>,
        /// Beds [jitter seeds of the fill's lattice] (table4): 1 is the presets'; others are
        /// other realisations of the same bed, runs named `..._seed<N>`.
        #[arg(long, value_delimiter = ',', default_value = "1")]
        seeds: Vec<u64>,
        /// Scene files (scenes).
        #[arg(long, value_delimiter = ',')]
        scenes: Vec<PathBuf>,
        /// Campaign folder: one subfolder per run.
        #[arg(long, default_value = "out/campaign")]
        out: PathBuf,
        /// End time of every run [s] (overrides the scenes).
        #[arg(long)]
        t_end: Option<f64>,
        /// Couple the Rust units directly, without the FMI boundary.
        #[arg(long)]
        in_process: bool,
        /// Print where each run stands (finished, in progress, pending and its bed's stage)
        /// and run nothing.
        #[arg(long)]
        status: bool,
        /// Wall time between checkpoints [s]; a unit as in scene files: `600`, `1s`, `"10 min"`.
        #[arg(long, value_parser = hotbed::units::parse_time_arg)]
        checkpoint_interval: Option<f64>,
        /// Run nothing: write the campaign as SLURM jobs into <out>/slurm/ (a bed-preparing job
        /// per bed, a job array with a task per run, submit.sh); see docs/cluster.md.
        #[arg(long)]
        slurm: bool,
        /// SLURM partition(s) of the jobs (with --slurm).
        #[arg(long)]
        partition: Option<String>,
        /// SLURM time limit of each job, e.g. 24:00:00 or 2-00:00:00 (with --slurm).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per job, the DEM's threads (with --slurm).
        #[arg(long)]
        cpus_per_task: Option<u32>,
        /// Run only run N (1-based; a SLURM array task): skipped if finished, resumed from its
        /// checkpoint if it has one, else started; without the campaign folder's lock.
        #[arg(long)]
        task: Option<usize>,
        /// With --task N: only make run N's bed in the bed cache (a SLURM prepare job).
        #[arg(long)]
        bed_only: bool,
    },
    /// The seed's Section 5 post-processing over a `campaign table4` folder: Table 3 and 4,
    /// Figs. 8-10 beside the seed's values (CSV, PNG and results.md).
    Validate {
        #[arg(default_value = "out/campaign")]
        campaign: PathBuf,
        #[arg(long, default_value = "validation")]
        out: PathBuf,
    },
    /// Print a preset scene as TOML (a starting point for your own).
    Scene { name: String },
    /// Benchmarks (they print figures; nothing is asserted).
    Bench {
        #[command(subcommand)]
        what: Bench,
    },
}

#[derive(Subcommand)]
enum Bench {
    /// Gas solver: time per fluid step and ICCG iterations on 30x2x80 and 64x64x64.
    Gas,
    /// DEM: particle-steps per second on a dense settled bed, 1 and 2 threads.
    Dem {
        /// Target particle counts.
        #[arg(long, value_delimiter = ',', default_value = "50000,130000")]
        particles: Vec<usize>,
        /// Thread counts.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// DEM steps per measurement.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// Also write the settled beds as LIGGGHTS data files into this folder.
        #[arg(long)]
        liggghts_data: Option<PathBuf>,
        /// Particle integrator: euler (the seed's scheme, the scene default) or velocity_verlet
        /// (what LIGGGHTS's fix nve/sphere does).
        #[arg(long, default_value = "euler")]
        integrator: String,
        /// Contact law path: auto (lane by lane where the CPU has AVX-512, the solver's
        /// default), scalar (one contact at a time), lanes (the lane stages, unvectorised where
        /// the CPU has no AVX-512) or both (scalar and lanes side by side, same bits).
        #[arg(long, default_value = "auto")]
        contacts: String,
        /// Force pass instruction set: auto (x86-64-v3 where the CPU has it, the solver's
        /// default), baseline (the baseline x86-64 copy) or both (side by side, same bits).
        #[arg(long, default_value = "auto")]
        isa: String,
        /// Tangential spring model: rescaled (the seed's, the scene default), liggghts_history
        /// (LIGGGHTS 3.8's `tangential history`, the model bench/liggghts/run.sh times LIGGGHTS
        /// with) or both (side by side).
        #[arg(long, default_value = "rescaled")]
        tangential: String,
        /// Leave out the host's ceiling for each thread count above 1 (that many independent
        /// 1-thread solvers at once, one more run per size and thread count).
        #[arg(long)]
        no_ceiling: bool,
    },
    /// A Scene B preset through the coupled path on its prepared bed: FMUs + master, in
    /// process, and the DEM alone with frozen gas fields, side by side, with stage shares.
    Coupled {
        /// A preset (default: the 3 mm Scene B, 900 K at 17.55 kg/(m2 s)).
        scene: Option<String>,
        #[arg(long, default_value_t = 200)]
        macro_steps: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Rounds of the four paths one after the other; figures are medians over them.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
    },
    /// The cost of the FMI boundary: the same scene through the FMUs and in process.
    Overhead {
        scene: Option<String>,
        #[arg(long, default_value_t = 0.02)]
        t_end: f64,
    },
    /// Stability map: stable / failed runs over macro step, jet velocity and DEM step (as a
    /// fraction of the contact time) for every scheme, each failure classed (CSV + PNG).
    Stability {
        scene: Option<String>,
        #[arg(long, default_value_t = 0.005)]
        t_end: f64,
        #[arg(long, default_value = "out/stability")]
        out: PathBuf,
    },
    /// Work-precision diagrams (wall time against error, log-log, Pareto front), CSV + PNG:
    /// a packed bed (Scene A, reduced) against Schumann over cell size, fluid and macro step,
    /// kernel width and convection scheme; any other scene against a tight reference over every
    /// coupling scheme at h = 1, 2, 4, 8 dt_fluid.
    Precision {
        scene: Option<String>,
        /// Simulated time (Scene A default 1.2 s; otherwise the scene's).
        #[arg(long)]
        t_end: Option<f64>,
        /// Scene A: lattice layers along the flow of the reduced bed.
        #[arg(long, default_value_t = 50)]
        layers: usize,
        #[arg(long, default_value = "bench-out/precision")]
        out: PathBuf,
    },
    /// Time saved by each skip (fixed particles, energy off, constant density, one unit
    /// alone, neighbour rebuilds at half skin) against the full model on the same scene, with
    /// the result difference each causes (table + CSV). SCENE: the tiny test scene by default.
    Skips {
        scene: Option<String>,
        #[arg(long)]
        t_end: Option<f64>,
        /// Repetitions of each pair (best wall time).
        #[arg(long, default_value_t = 3)]
        reps: usize,
        #[arg(long, default_value = "bench-out/skips")]
        out: PathBuf,
    },
    /// The DEM decomposed over ranks (threads of this process joined by channels, one core
    /// each) against the threaded DEM on as many threads, side by side, same bits checked:
    /// wall times, bytes per DEM step and per communication step, time in collectives, work
    /// imbalance; and one thread, for the per-core rate.
    Ranks {
        /// Lattice beds of 2 mm glass of these particle counts.
        #[arg(long, value_delimiter = ',', default_value = "60000")]
        particles: Vec<usize>,
        /// Also the prepared beds of these presets or scene files.
        #[arg(long, value_delimiter = ',')]
        scene: Vec<String>,
        /// Ranks (and threads of the threaded side).
        #[arg(long, default_value_t = 2)]
        ranks: usize,
        /// Communication steps of 10 DEM steps.
        #[arg(long, default_value_t = 20)]
        steps: usize,
    },
    /// Iterations per macro step of the iterative scheme: constant, Aitken and IQN-ILS side by side.
    Iterations {
        scene: Option<String>,
        #[arg(long, default_value_t = 0.005)]
        t_end: f64,
        #[arg(long, default_value_t = 1e-8)]
        tolerance: f64,
    },
    /// Coupling study: each scheme's error at several macro steps against a tight reference.
    Coupling {
        scene: Option<String>,
        #[arg(long, default_value_t = 0.01)]
        t_end: f64,
    },
}

/// The number of ranks a launcher gave this process (Open MPI's `mpirun`, or a PMI launcher:
/// MPICH's and Intel MPI's `mpiexec`, `srun --mpi=pmi2`), if it was started by one.
fn launched_ranks() -> Option<usize> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.trim().parse().ok())
}

/// This process's rank by the launcher's environment, if it says.
fn launched_rank() -> Option<usize> {
    ["OMPI_COMM_WORLD_RANK", "PMI_RANK"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.trim().parse().ok())
}

/// Under a launcher with `ranks` > 1: why this command cannot run there, if it cannot.
fn refuse_ranks(command: Option<&Command>, ranks: usize) -> Option<String> {
    if cfg!(not(feature = "mpi")) {
        return Some(format!(
            "started on {ranks} MPI ranks, but this hotbed was built without the `mpi` feature: \
             cargo build --release --features mpi"
        ));
    }
    match command {
        Some(Command::Run {
            in_process: true, ..
        }) => None,
        Some(Command::Run { .. }) | None => Some(format!(
            "started on {ranks} MPI ranks: only `hotbed run SCENE --in-process` decomposes the \
             DEM over ranks (the FMUs step in their own libraries and do not); add --in-process, \
             or run without mpirun"
        )),
        Some(_) => Some(format!(
            "started on {ranks} MPI ranks: only `hotbed run SCENE --in-process` runs under \
             mpirun; run this command without it"
        )),
    }
}

/// Rank 0's figures of a decomposed run (bytes it sent, time in the collectives), one line.
#[cfg(feature = "mpi")]
fn traffic_line(ranks: usize, t: &hotbed::dem::cluster::Traffic) -> String {
    let get = |a: &std::sync::atomic::AtomicU64| a.load(std::sync::atomic::Ordering::Relaxed);
    let (dem_steps, comm_steps) = (get(&t.dem_steps), get(&t.comm_steps));
    let per_dem = |a| get(a) as f64 / dem_steps.max(1) as f64;
    let per_comm = |a| get(a) as f64 / comm_steps.max(1) as f64;
    format!(
        "mpi: {ranks} ranks, {dem_steps} DEM steps in {comm_steps} communication steps; rank 0 \
         sent {:.0} B per DEM step (ghosts {:.0}, reductions {:.0}) and {:.0} B per \
         communication step (gas, heat rates and coupling sums {:.0}, neighbour-list rebuilds \
         {:.0}, whole windows handed out {:.0}, refreshes {:.0}); {:.3} s in collectives \
         ({:.1} us per DEM step)",
        per_dem(&t.ghosts) + per_dem(&t.reductions),
        per_dem(&t.ghosts),
        per_dem(&t.reductions),
        per_comm(&t.macro_steps)
            + per_comm(&t.rebuilds)
            + per_comm(&t.handouts)
            + per_comm(&t.refreshes),
        per_comm(&t.macro_steps),
        per_comm(&t.rebuilds),
        per_comm(&t.handouts),
        per_comm(&t.refreshes),
        get(&t.wait_ns) as f64 * 1e-9,
        per_dem(&t.wait_ns) * 1e-3,
    )
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    // Under mpirun: only `run --in-process` decomposes (every rank refuses anything else;
    // rank 0 says why).
    let ranks = launched_ranks();
    if let Some(why) = ranks
        .filter(|&n| n > 1)
        .and_then(|n| refuse_ranks(cli.command.as_ref(), n))
    {
        if launched_rank().unwrap_or(0) == 0 {
            eprintln!("hotbed: error: {why}");
        }
        return ExitCode::from(2);
    }
    // A decomposed run: every rank initialises MPI; the ranks but 0 step the windows rank 0
    // hands out and end when it is done; rank 0 runs the scene as without MPI.
    #[cfg(feature = "mpi")]
    let mpi = match (ranks, &cli.command) {
        (
            Some(_),
            Some(Command::Run {
                in_process: true, ..
            }),
        ) => match hotbed::mpi::initialize() {
            Ok((universe, comm)) => {
                if hotbed::dem::cluster::Comm::rank(&comm) > 0 {
                    return serve(universe, comm);
                }
                let size = hotbed::dem::cluster::Comm::size(&comm);
                let traffic = hotbed::dem::cluster::install(std::sync::Arc::new(comm));
                Some((universe, size, traffic))
            }
            Err(e) => {
                eprintln!("hotbed: error: {e}");
                return ExitCode::from(2);
            }
        },
        _ => None,
    };
    // SIGINT/SIGTERM: a run stops at its next macro step with a checkpoint; anything else
    // removes its temporary folders and exits.
    if let Err(e) = hotbed::interrupt::install() {
        eprintln!("hotbed: warning: cannot watch for SIGINT/SIGTERM: {e}");
    }
    let code = dispatch(cli);
    #[cfg(feature = "mpi")]
    if let Some((universe, size, traffic)) = mpi {
        // The other ranks' serve returns; then MPI_Finalize (the universe's drop).
        hotbed::dem::cluster::finish();
        if traffic
            .comm_steps
            .load(std::sync::atomic::Ordering::Relaxed)
            > 0
        {
            println!("{}", traffic_line(size, &traffic));
        }
        drop(universe);
    }
    code
}

/// On a rank but 0: step the windows of rank 0's run until it ends. A signal is rank 0's to
/// act on (mpirun passes SIGINT/SIGTERM to every rank): rank 0 stops at its next macro step
/// with a checkpoint and then ends this loop, so here they are ignored.
#[cfg(feature = "mpi")]
fn serve(universe: mpi::environment::Universe, comm: hotbed::mpi::MpiComm) -> ExitCode {
    // SAFETY: setting a signal's disposition to SIG_IGN has no handler to race with; nothing
    // else in this process has installed one for SIGINT or SIGTERM.
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_IGN);
        libc::signal(libc::SIGTERM, libc::SIG_IGN);
    }
    let rank = hotbed::dem::cluster::Comm::rank(&comm);
    let r = hotbed::dem::cluster::serve(std::sync::Arc::new(comm));
    drop(universe);
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hotbed: error: rank {rank}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Run the command.
fn dispatch(cli: Cli) -> ExitCode {
    let mut exit_code: u8 = 1;
    let result = match cli.command.unwrap_or(Command::Run {
        scene: None,
        scheme: None,
        macro_step: None,
        t_end: None,
        out: None,
        in_process: false,
        extrapolate: false,
        resume: None,
        checkpoint_interval: None,
        animate: false,
    }) {
        Command::Run {
            scene,
            scheme,
            macro_step,
            t_end,
            out,
            in_process,
            extrapolate,
            resume,
            checkpoint_interval,
            animate,
        } => (|| {
            let mut s = hotbed::presets::load(scene.as_deref().unwrap_or("default"))
                .map_err(|e| e.to_string())?;
            if extrapolate {
                s.coupling.extrapolate = true;
            }
            let opts = RunOptions {
                scheme,
                macro_step,
                t_end,
                out_dir: out,
                in_process,
                resume,
                checkpoint_interval,
                refuse_overwrite: true,
                animate,
                ..Default::default()
            };
            println!("hotbed: running scene `{}` ({})", s.name, s.description);
            let rec = hotbed::run::run_scene(&s, &opts).map_err(|e| {
                if let hotbed::run::RunError::Interrupted { signal, .. } = &e {
                    exit_code = 128 + *signal as u8;
                }
                e.to_string()
            })?;
            let out = opts
                .resume
                .or(opts.out_dir)
                .unwrap_or_else(|| PathBuf::from(&s.output.dir));
            println!(
                "done: {} macro steps in {:.1} s; results in {}",
                rec.steps,
                rec.wall_seconds,
                out.display()
            );
            let summary = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
            println!("{summary}");
            Ok(())
        })(),
        Command::Export { scene, out, ssp } => (|| {
            let s = hotbed::presets::load(&scene).map_err(|e| e.to_string())?;
            let paths = hotbed::export::export_scene(&s, &out).map_err(|e| e.to_string())?;
            for p in &paths {
                println!("wrote {}", p.display());
            }
            if ssp {
                let p = hotbed::ssp::export_scene_ssp(&s, &paths, &out)?;
                println!("wrote {}", p.display());
            }
            Ok(())
        })(),
        Command::Cosim {
            system,
            out,
            scheme,
        } => hotbed::cosim::run(&system, &out, scheme.as_deref())
            .map(|p| println!("wrote {}", p.display())),
        Command::Campaign {
            what,
            sizes,
            fluxes,
            temperatures,
            fill_heights,
            seeds,
            scenes,
            out,
            t_end,
            in_process,
            checkpoint_interval,
            status,
            slurm,
            partition,
            time,
            cpus_per_task,
            task,
            bed_only,
        } => (|| {
            let (runs, out) = match what.as_str() {
                "table4" => (
                    hotbed::campaign::table4(
                        &sizes,
                        &fluxes,
                        &temperatures,
                        &fill_heights,
                        &seeds,
                    )?,
                    out,
                ),
                "scenes" if !scenes.is_empty() => (hotbed::campaign::from_files(&scenes)?, out),
                "scenes" => return Err("campaign scenes: give --scenes a.toml,b.toml".into()),
                dir if hotbed::campaign::plan::is_campaign(dir) => {
                    hotbed::campaign::plan::load(dir)?
                }
                other => {
                    return Err(format!(
                        "campaign `{other}`: use `table4`, `scenes --scenes a.toml,b.toml` or a \
                         campaign folder (one with plan/plan.json)"
                    ))
                }
            };
            let opts = hotbed::campaign::CampaignOptions {
                out,
                t_end,
                in_process,
                checkpoint_interval,
                quiet: false,
                task,
                bed_only,
            };
            let slurm = hotbed::campaign::slurm::options(slurm, partition, time, cpus_per_task)?;
            hotbed::campaign::check_modes(&opts, status, slurm.is_some())?;
            if status {
                for line in hotbed::campaign::status(&runs, &opts) {
                    println!("{line}");
                }
                return Ok(());
            }
            if let Some(s) = slurm {
                for p in hotbed::campaign::slurm::write(&runs, &opts, &s)? {
                    println!("wrote {}", p.display());
                }
                return Ok(());
            }
            let states = hotbed::campaign::run(&runs, &opts).map_err(|e| {
                if let hotbed::run::RunError::Interrupted { signal, .. } = &e {
                    exit_code = 128 + *signal as u8;
                }
                e.to_string()
            })?;
            for s in states {
                println!("{:32} {}", s.name, s.state);
            }
            Ok(())
        })(),
        Command::Validate { campaign, out } => {
            hotbed::validate::report(&campaign, &out).map(|p| println!("wrote {}", p.display()))
        }
        Command::Scene { name } => hotbed::presets::load(&name)
            .map(|s| print!("{}", s.to_toml()))
            .map_err(|e| e.to_string()),
        Command::Bench { what } => match what {
            Bench::Gas => hotbed::bench::gas(),
            Bench::Dem {
                particles,
                threads,
                steps,
                liggghts_data,
                integrator,
                contacts,
                isa,
                tangential,
                no_ceiling,
            } => hotbed::bench::dem(
                &particles,
                &threads,
                steps,
                liggghts_data.as_deref(),
                hotbed::bench::DemChoices {
                    integrator: &integrator,
                    contacts: &contacts,
                    isa: &isa,
                    tangential: &tangential,
                    ceiling: !no_ceiling,
                },
            ),
            Bench::Coupled {
                scene,
                macro_steps,
                threads,
                repeat,
            } => hotbed::bench::coupled::bench(&hotbed::bench::coupled::Options {
                scene: scene.unwrap_or_else(|| "scene_b_d3_t900_f17.55".into()),
                macro_steps,
                threads,
                repeat,
            }),
            Bench::Overhead { scene, t_end } => {
                hotbed::bench::overhead(scene.as_deref().unwrap_or("default"), t_end)
            }
            Bench::Stability { scene, t_end, out } => {
                hotbed::bench::stability::map(scene.as_deref().unwrap_or("default"), t_end, &out)
                    .map(|p| println!("wrote {}", p.display()))
            }
            Bench::Iterations {
                scene,
                t_end,
                tolerance,
            } => hotbed::bench::iterations(scene.as_deref().unwrap_or("default"), t_end, tolerance),
            Bench::Precision {
                scene,
                t_end,
                layers,
                out,
            } => hotbed::bench::precision::bench(
                scene.as_deref().unwrap_or("scene_a"),
                &out,
                t_end,
                hotbed::bench::precision::SceneAReduction {
                    layers,
                    ..Default::default()
                },
            ),
            Bench::Skips {
                scene,
                t_end,
                reps,
                out,
            } => hotbed::bench::skips::bench(
                scene
                    .as_deref()
                    .unwrap_or(hotbed::bench::skips::DEFAULT_SCENE),
                t_end,
                reps,
                &out,
            )
            .map(|_| ()),
            Bench::Ranks {
                particles,
                scene,
                ranks,
                steps,
            } => hotbed::bench::ranks::ranks(&particles, &scene, ranks.max(1), steps.max(1)),
            Bench::Coupling { scene, t_end } => {
                hotbed::bench::coupling_study(scene.as_deref().unwrap_or("default"), t_end)
            }
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hotbed: error: {e}");
            // Stopped by a signal anywhere (a run, a bed being settled or fluidised): 128 + it.
            match hotbed::interrupt::requested() {
                Some(sig) if exit_code == 1 => ExitCode::from(128 + sig as u8),
                _ => ExitCode::from(exit_code),
            }
        }
    }
}
