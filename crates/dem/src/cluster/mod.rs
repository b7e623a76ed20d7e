//! The DEM decomposed over ranks (MPI, or threads of one process for tests), bit-identical to
//! the threaded run for any number of ranks.
//!
//! The threaded force pass already cuts the particles (sorted by bin with the box's longest
//! axis slowest: slabs across the bed height in every preset) into chunks whose pairs reach at most into the next chunk, and fixes the
//! order of every sum by the chunks (see [`crate::neighbour`]). A rank owns a run of whole
//! chunks and holds one more chunk on each side as ghosts (a chunk is at least as long as the
//! longest pair, so at least one cut-off deep). It runs the contact jobs of its own chunks and
//! of the ghost chunk before them, in the threaded pass's two colours: every force of its own
//! particles is then summed in the threaded order, from the same numbers.
//!
//! What moves, and when (see [`Traffic`]):
//! * every DEM step: the ghosts' positions, velocities and spins from their owners; a small
//!   reduction (escape, worst overlap, the rebuild flag, a stop request);
//! * at a neighbour-list rebuild: the windows are collected on rank 0, which re-sorts and
//!   rebuilds the list as the threaded run does and hands out new windows (cut by particle
//!   count, so the ranks stay balanced to a chunk);
//! * every communication step: rank 0 sends the gas fields and the windows, and collects the
//!   windows after the DEM steps; the coupling fields are mapped on rank 0, in the threaded
//!   order, from the collected state.
//!
//! Rank 0 thus holds the whole state at every communication point, so a checkpoint written
//! under N ranks is the threaded run's, byte for byte, and resumes under any other N.

pub use crate::comm::{Comm, ThreadComm, Traffic};

use crate::batch::ContactPath;
use crate::coupling::GasFields;
use crate::isa::ForceIsa;
use crate::solver::WindowCtx;
use crate::{DemError, DemSolver};
use hotbed_model::properties::PropertyLaw;
use hotbed_model::scene::Skips;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// What rank 0 tells the others.
#[derive(Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)] // one a step, serialized at once
enum Command {
    /// Advance the windows by `h` \[s\] (with the gas, its property law's name and reference
    /// temperature): new windows handed out (`full`, with the porosity at the current
    /// positions), or the ones the ranks hold (with the porosity if rank 0 has it, else the
    /// ranks map it), whose last coupling fields' heat rates were taken up (`consumed`) or
    /// not (then they are mapped now, as the threaded step does).
    Advance {
        h: f64,
        gas: Option<(GasFields, String, f64)>,
        porosity: Option<Vec<f64>>,
        skips: Skips,
        full: bool,
        consumed: bool,
    },
    /// Send rank 0 the state of the own particles (heat rates: the last coupling fields' if
    /// `consumed`).
    Refresh { consumed: bool },
    /// Send rank 0 each own particle's kinetic energy, temperature and enthalpy.
    Sums,
    /// The run is over.
    Quit,
}

/// Tags of collected states, unique in this process.
static NEXT_TAG: AtomicU64 = AtomicU64::new(1);

/// What a command gave: rank 0's whole state back, the step's result, the sums.
type Ran = (Option<DemSolver>, Result<(), DemError>, Option<[f64; 3]>);

/// Every rank's side of one command (rank 0 with its whole state in the window's mirror).
struct Rank {
    comm: Arc<dyn Comm>,
    traffic: Arc<Traffic>,
    /// The window between communication steps.
    kept: Option<DemSolver>,
}

impl Rank {
    /// Run `cmd` (rank 0 passes its whole state in `mirror` for an advance or a refresh and
    /// gets it back). Errors of the step are found by every rank alike.
    fn run(
        &mut self,
        cmd: Command,
        mirror: Option<DemSolver>,
        stop: &dyn Fn() -> Option<String>,
    ) -> Result<Ran, String> {
        match cmd {
            Command::Quit => Ok((mirror, Ok(()), None)),
            Command::Sums => {
                let w = self.kept.as_ref().ok_or("no window to sum")?;
                Ok((mirror, Ok(()), w.window_sums()))
            }
            Command::Refresh { consumed } => {
                let w = self.kept.as_mut().ok_or("no window to collect")?;
                let ctx = w.window.as_mut().expect("a window");
                ctx.mirror = mirror.map(Box::new);
                w.collect(consumed);
                let ctx = w.window.as_mut().expect("a window");
                Ok((ctx.mirror.take().map(|m| *m), Ok(()), None))
            }
            Command::Advance {
                h,
                gas,
                porosity,
                skips,
                full,
                consumed,
            } => {
                let gas = gas.map(|(mut g, law, t_ref)| {
                    g.properties = PropertyLaw::from_name(&law).unwrap_or_default();
                    g.t_ref = t_ref;
                    g
                });
                let settings = match &mirror {
                    Some(m) => (m.skips, m.contact_path(), m.force_isa()),
                    None => (skips, ContactPath::Auto, ForceIsa::Auto),
                };
                let mut w = match self.kept.take() {
                    _ if full => {
                        let ctx = WindowCtx::new(
                            self.comm.clone(),
                            self.traffic.clone(),
                            porosity.unwrap_or_default(),
                            mirror.map(Box::new),
                        );
                        DemSolver::hand_out(ctx, settings)
                    }
                    Some(mut w) => {
                        let ctx = w.window.as_mut().expect("a window");
                        ctx.mirror = mirror.map(Box::new);
                        w.resume_window(gas.as_ref(), h, porosity, consumed);
                        w
                    }
                    None => return Err("rank 0 kept windows this rank does not hold".into()),
                };
                w.skips = skips;
                let r = w.advance_polled(h, gas.as_ref(), stop);
                if let (Ok(()), Some(g)) = (&r, &gas) {
                    w.window_coupling(g, h);
                }
                w.report_step();
                let ctx = w.window.as_mut().expect("a window");
                let mirror = ctx.mirror.take().map(|m| *m);
                self.kept = Some(w);
                Ok((mirror, r, None))
            }
        }
    }
}

/// Rank 0's side of a decomposed run: its own window between communication steps, and the
/// tag of the whole state the windows hold.
pub struct Session {
    rank: Rank,
    tag: u64,
    /// Whether the windows are ahead of the whole state of tag `tag` (it then holds only the
    /// step's scalars and coupling fields until [`Session::refresh`]).
    ahead: bool,
    /// The porosity the ranks mapped at the end of the last step, with its state's tag.
    porosity: Option<(u64, Vec<f64>)>,
    /// The sums of the state of a tag.
    sums: Option<(u64, [f64; 3])>,
}

impl Session {
    /// Rank 0's side on `comm` (the other ranks run [`serve`]), counting into `traffic`.
    pub fn new(comm: Arc<dyn Comm>, traffic: Arc<Traffic>) -> Session {
        assert_eq!(comm.rank(), 0, "a session runs on rank 0");
        Session {
            rank: Rank {
                comm,
                traffic,
                kept: None,
            },
            tag: 0,
            ahead: false,
            porosity: None,
            sums: None,
        }
    }

    /// The counters of what this rank sent.
    pub fn traffic(&self) -> &Arc<Traffic> {
        &self.rank.traffic
    }

    /// End the other ranks' [`serve`].
    pub fn quit(&self) {
        quit(&*self.rank.comm);
    }

    fn send(&self, cmd: &Command) {
        let b = bincode::serialize(cmd).expect("plain data serializes");
        let t = &self.rank.traffic;
        t.add(&t.macro_steps, b.len() * (self.rank.comm.size() - 1));
        self.rank.comm.broadcast(0, b);
    }

    /// Whether `dem` is the state whose windows have stepped on since (only its scalars and
    /// coupling fields are current).
    pub fn is_behind(&self, dem: &DemSolver) -> bool {
        self.ahead && dem.sync_tag() == Some(self.tag)
    }

    /// Bring `dem` up to its windows if it is behind them ([`Session::is_behind`]): the ranks
    /// send the state of their own particles.
    pub fn refresh(&mut self, dem: &mut DemSolver) {
        if !self.is_behind(dem) {
            return;
        }
        let placeholder = dem.empty_like();
        let whole = std::mem::replace(dem, placeholder);
        *dem = self.refreshed(whole);
        self.ahead = false;
    }

    /// `dem`'s state brought up to its windows (a copy if it is behind, else None).
    pub fn collected(&mut self, dem: &DemSolver) -> Option<DemSolver> {
        self.is_behind(dem).then(|| self.refreshed(dem.clone()))
    }

    fn refreshed(&mut self, whole: DemSolver) -> DemSolver {
        let cmd = Command::Refresh {
            consumed: whole.heat_rate_valid(),
        };
        self.send(&cmd);
        let (m, _, _) = self
            .rank
            .run(cmd, Some(whole), &|| None)
            .expect("rank 0 holds its window");
        m.expect("rank 0 keeps the whole state")
    }

    /// (kinetic energy \[J\], sum of the temperatures \[K\], enthalpy \[J\]) of `dem` in the
    /// threaded order, from the ranks if `dem` is behind them (None if it is not).
    pub fn sums(&mut self, dem: &DemSolver) -> Option<[f64; 3]> {
        if !self.is_behind(dem) {
            return None;
        }
        if let Some((tag, s)) = self.sums {
            if tag == self.tag {
                return Some(s);
            }
        }
        self.send(&Command::Sums);
        let (_, _, s) = self
            .rank
            .run(Command::Sums, None, &|| None)
            .expect("rank 0 holds its window");
        let s = s.expect("rank 0 adds the sums");
        self.sums = Some((self.tag, s));
        Some(s)
    }

    /// Advance the whole state `dem` by `h` on the ranks: [`DemSolver::advance_polled`]'s
    /// bits. The windows are handed out from `dem` unless they hold it already (the state
    /// they stepped last, changed since only by taking up its coupling fields). After the
    /// step `dem` holds its scalars and coupling fields, and is behind the windows until
    /// [`Session::refresh`].
    pub fn advance(
        &mut self,
        dem: &mut DemSolver,
        h: f64,
        gas: Option<&GasFields>,
        stop: &dyn Fn() -> Option<String>,
    ) -> Result<(), DemError> {
        // Refused before anything is sent, as the threaded advance refuses it.
        let nsub = dem.substeps(h)?;
        let held = self.rank.kept.is_some() && dem.sync_tag() == Some(self.tag);
        let full = !held;
        let porosity = match gas {
            // What the threaded step's heat_particles does first, on the whole state.
            Some(g) if full => {
                dem.ensure_heat_rates(g, h);
                Some(dem.porosity())
            }
            Some(_) => match self.porosity.take() {
                Some((tag, p)) if tag == self.tag => Some(p),
                _ => None,
            },
            None => None,
        };
        let law = |g: &GasFields| {
            PropertyLaw::ALL
                .iter()
                .find(|(l, _)| *l == g.properties)
                .map_or("constant", |(_, n)| n)
                .to_string()
        };
        let cmd = Command::Advance {
            h,
            gas: gas.map(|g| (g.clone(), law(g), g.t_ref)),
            porosity,
            skips: dem.skips,
            full,
            consumed: dem.heat_rate_valid(),
        };
        self.send(&cmd);
        let placeholder = dem.empty_like();
        let whole = std::mem::replace(dem, placeholder);
        let (m, r, _) = self
            .rank
            .run(cmd, Some(whole), stop)
            .expect("rank 0 holds its window");
        *dem = m.expect("rank 0 keeps the whole state");
        self.tag = NEXT_TAG.fetch_add(1, Ordering::Relaxed);
        dem.set_sync_tag(self.tag);
        self.ahead = true;
        // The porosity at the positions now, for the next step's gas at the particles.
        let w = self.rank.kept.as_ref().expect("a window");
        self.porosity = (r.is_ok() && gas.is_some()).then(|| (self.tag, w.window_porosity()));
        let t = &self.rank.traffic;
        t.comm_steps.fetch_add(1, Ordering::Relaxed);
        t.dem_steps.fetch_add(nsub as u64, Ordering::Relaxed);
        r
    }
}

/// The session this process's DEM units step on (installed on rank 0).
static INSTALLED: Mutex<Option<Session>> = Mutex::new(None);

fn installed() -> std::sync::MutexGuard<'static, Option<Session>> {
    INSTALLED.lock().unwrap_or_else(|e| e.into_inner())
}

/// On rank 0: from now on every [`crate::DemUnit`] of this process advances its particles on
/// the ranks of `comm` (the others run [`serve`]). Returns the counters of what it sends.
pub fn install(comm: Arc<dyn Comm>) -> Arc<Traffic> {
    let traffic = Arc::new(Traffic::default());
    *installed() = Some(Session::new(comm, traffic.clone()));
    traffic
}

/// On rank 0, at the end: the other ranks' [`serve`] returns; the units step on their own
/// threads again.
pub fn finish() {
    if let Some(s) = installed().take() {
        s.quit();
    }
}

/// On rank 0: end the other ranks' [`serve`].
pub fn quit(comm: &dyn Comm) {
    comm.broadcast(0, bincode::serialize(&Command::Quit).expect("serializes"));
}

/// The counters of the installed session, if any.
pub fn traffic() -> Option<Arc<Traffic>> {
    installed().as_ref().map(|s| s.traffic().clone())
}

/// [`DemSolver::advance_polled`] on the installed session's ranks, or on this process's
/// threads if none is installed: the same bits either way. On the ranks `dem` is then behind
/// them (see [`refresh`]).
pub fn advance(
    dem: &mut DemSolver,
    h: f64,
    gas: Option<&GasFields>,
    stop: &dyn Fn() -> Option<String>,
) -> Result<(), DemError> {
    match installed().as_mut() {
        Some(s) => s.advance(dem, h, gas, stop),
        None => dem.advance_polled(h, gas, stop),
    }
}

/// Bring `dem` up to the installed session's ranks if it is behind them (before reading its
/// particles, copying or saving it).
pub fn refresh(dem: &mut DemSolver) {
    if let Some(s) = installed().as_mut() {
        s.refresh(dem);
    }
}

/// `dem` brought up to the ranks: a copy if it is behind them, else None (use `dem`).
pub fn collected(dem: &DemSolver) -> Option<DemSolver> {
    installed().as_mut().and_then(|s| s.collected(dem))
}

/// (kinetic energy \[J\], mean temperature \[K\], enthalpy \[J\]) of `dem`, from the ranks if it
/// is behind them: the threaded sums' bits either way.
pub fn scalars(dem: &DemSolver) -> [f64; 3] {
    match installed().as_mut().and_then(|s| s.sums(dem)) {
        Some([ke, t, h]) => [ke, t / dem.len().max(1) as f64, h],
        None => [dem.kinetic_energy(), dem.mean_temperature(), dem.enthalpy()],
    }
}

/// On every rank but 0: step the windows rank 0 hands out until it ends the run.
pub fn serve(comm: Arc<dyn Comm>) -> Result<(), String> {
    serve_counted(comm, Arc::new(Traffic::default()))
}

/// [`serve`], counting what this rank sends into `traffic` (ranks that are threads of one
/// process may share one).
pub fn serve_counted(comm: Arc<dyn Comm>, traffic: Arc<Traffic>) -> Result<(), String> {
    let mut rank = Rank {
        comm: comm.clone(),
        traffic,
        kept: None,
    };
    loop {
        let b = comm.broadcast(0, Vec::new());
        let cmd: Command =
            bincode::deserialize(&b).map_err(|e| format!("rank 0's command: {e}"))?;
        if matches!(cmd, Command::Quit) {
            return Ok(());
        }
        // A step's errors are found by every rank alike; rank 0 reports them.
        let _ = rank.run(cmd, None, &|| None)?;
    }
}
