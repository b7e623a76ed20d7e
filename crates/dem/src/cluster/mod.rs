//! The DEM decomposed over ranks (MPI, or threads of one process for tests), bit-identical to
//! the threaded run for any number of ranks.
//!
//! The threaded force pass already cuts the particles (sorted by bin, z slowest: slabs along
//! the bed height) into chunks whose pairs reach at most into the next chunk, and fixes the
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

mod comm;

pub(crate) use comm::sent;
pub use comm::{Comm, ThreadComm, Traffic};

use crate::batch::ContactPath;
use crate::coupling::GasFields;
use crate::isa::ForceIsa;
use crate::solver::{Which, WindowCtx};
use crate::{DemError, DemSolver};
use hotbed_model::properties::PropertyLaw;
use hotbed_model::scene::Skips;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// What rank 0 tells the others at every communication step.
#[derive(Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)] // one a step, serialized at once
enum Command {
    /// Advance the windows by `h` \[s\] (with the gas, its property law's name and reference
    /// temperature, and the porosity mapped at the current positions): new windows handed out
    /// (`full`), or the ones the ranks hold with the heat rates rank 0 mapped since.
    Advance {
        h: f64,
        gas: Option<(GasFields, String, f64)>,
        porosity: Vec<f64>,
        skips: Skips,
        full: bool,
    },
    /// The run is over.
    Quit,
}

/// Tags of collected states, unique in this process.
static NEXT_TAG: AtomicU64 = AtomicU64::new(1);

/// Rank 0's side of a decomposed run: its own window between communication steps, and the
/// tag of the whole state the windows hold.
pub struct Session {
    comm: Arc<dyn Comm>,
    traffic: Arc<Traffic>,
    window: Option<DemSolver>,
    tag: u64,
    /// The porosity the ranks mapped at the end of the last step, with its state's tag.
    porosity: Option<(u64, Vec<f64>)>,
}

impl Session {
    /// Rank 0's side on `comm` (the other ranks run [`serve`]), counting into `traffic`.
    pub fn new(comm: Arc<dyn Comm>, traffic: Arc<Traffic>) -> Session {
        assert_eq!(comm.rank(), 0, "a session runs on rank 0");
        Session {
            comm,
            traffic,
            window: None,
            tag: 0,
            porosity: None,
        }
    }

    /// The counters of what this rank sent.
    pub fn traffic(&self) -> &Arc<Traffic> {
        &self.traffic
    }

    /// End the other ranks' [`serve`].
    pub fn quit(&self) {
        quit(&*self.comm);
    }

    /// Advance the whole state `dem` by `h` on the ranks: [`DemSolver::advance_polled`]'s
    /// bits. The windows are handed out from `dem` unless they hold it already (it is the
    /// state they were collected into last, changed since only by its coupling fields: then
    /// only the heat rates go out); after the DEM steps what changed is collected into `dem`.
    pub fn advance(
        &mut self,
        dem: &mut DemSolver,
        h: f64,
        gas: Option<&GasFields>,
        stop: &dyn Fn() -> Option<String>,
    ) -> Result<(), DemError> {
        // Refused before anything is sent, as the threaded advance refuses it.
        let nsub = dem.substeps(h)?;
        let full = self.window.is_none() || dem.sync_tag() != Some(self.tag);
        let porosity = match gas {
            Some(g) => {
                // What the threaded step's heat_particles does first, here on the whole state
                // (the ranks' fields of the last step, if that is where it comes from).
                dem.ensure_heat_rates(g, h);
                match self.porosity.take() {
                    Some((tag, p)) if !full && tag == self.tag => p,
                    _ => dem.porosity(),
                }
            }
            None => Vec::new(),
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
            porosity: porosity.clone(),
            skips: dem.skips,
            full,
        };
        let b = bincode::serialize(&cmd).expect("plain data serializes");
        let t = &self.traffic;
        t.add(&t.macro_steps, b.len() * (self.comm.size() - 1));
        self.comm.broadcast(0, b);
        let settings = (dem.skips, dem.contact_path(), dem.force_isa());
        let placeholder = dem.empty_like();
        let whole = std::mem::replace(dem, placeholder);
        let mut w = match self.window.take() {
            Some(mut w) if !full => {
                let ctx = w.window.as_mut().expect("a window");
                ctx.porosity = porosity;
                ctx.mirror = Some(Box::new(whole));
                w.receive_heat_rates();
                w
            }
            _ => {
                let ctx = WindowCtx::new(
                    self.comm.clone(),
                    self.traffic.clone(),
                    porosity,
                    Some(Box::new(whole)),
                );
                DemSolver::hand_out(ctx, settings, Which::HandOut)
            }
        };
        let r = w.advance_polled(h, gas, stop);
        let mapped = matches!((&r, gas), (Ok(()), Some(_)));
        if let (true, Some(g)) = (mapped, gas) {
            w.window_coupling(g, h);
        }
        w.collect(Which::MacroStep);
        let ctx = w.window.as_mut().expect("a window");
        *dem = *ctx.mirror.take().expect("rank 0 keeps the whole state");
        self.tag = NEXT_TAG.fetch_add(1, Ordering::Relaxed);
        // The porosity at the positions now, for the next step's gas at the particles.
        self.porosity = mapped.then(|| (self.tag, ctx.porosity.clone()));
        dem.set_sync_tag(self.tag);
        self.window = Some(w);
        t.comm_steps.fetch_add(1, Ordering::Relaxed);
        t.dem_steps.fetch_add(nsub as u64, Ordering::Relaxed);
        r
    }
}

/// The session this process's DEM units step on (installed on rank 0).
static INSTALLED: Mutex<Option<Session>> = Mutex::new(None);

/// On rank 0: from now on every [`crate::DemUnit`] of this process advances its particles on
/// the ranks of `comm` (the others run [`serve`]). Returns the counters of what it sends.
pub fn install(comm: Arc<dyn Comm>) -> Arc<Traffic> {
    let traffic = Arc::new(Traffic::default());
    *INSTALLED.lock().unwrap_or_else(|e| e.into_inner()) =
        Some(Session::new(comm, traffic.clone()));
    traffic
}

/// On rank 0, at the end: the other ranks' [`serve`] returns; the units step on their own
/// threads again.
pub fn finish() {
    if let Some(s) = INSTALLED.lock().unwrap_or_else(|e| e.into_inner()).take() {
        s.quit();
    }
}

/// On rank 0: end the other ranks' [`serve`].
pub fn quit(comm: &dyn Comm) {
    comm.broadcast(0, bincode::serialize(&Command::Quit).expect("serializes"));
}

/// The counters of the installed session, if any.
pub fn traffic() -> Option<Arc<Traffic>> {
    INSTALLED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .as_ref()
        .map(|s| s.traffic.clone())
}

/// [`DemSolver::advance_polled`] on the installed session's ranks, or on this process's
/// threads if none is installed: the same bits either way.
pub fn advance(
    dem: &mut DemSolver,
    h: f64,
    gas: Option<&GasFields>,
    stop: &dyn Fn() -> Option<String>,
) -> Result<(), DemError> {
    let mut installed = INSTALLED.lock().unwrap_or_else(|e| e.into_inner());
    match installed.as_mut() {
        Some(s) => s.advance(dem, h, gas, stop),
        None => dem.advance_polled(h, gas, stop),
    }
}

/// On every rank but 0: step the windows rank 0 hands out until it ends the run.
pub fn serve(comm: Arc<dyn Comm>) -> Result<(), String> {
    serve_counted(comm, Arc::new(Traffic::default()))
}

/// [`serve`], counting what this rank sends into `traffic` (ranks that are threads of one
/// process may share one).
pub fn serve_counted(comm: Arc<dyn Comm>, traffic: Arc<Traffic>) -> Result<(), String> {
    let mut kept: Option<DemSolver> = None;
    loop {
        let b = comm.broadcast(0, Vec::new());
        let cmd: Command =
            bincode::deserialize(&b).map_err(|e| format!("rank 0's command: {e}"))?;
        let (h, gas, porosity, skips, full) = match cmd {
            Command::Quit => return Ok(()),
            Command::Advance {
                h,
                gas,
                porosity,
                skips,
                full,
            } => (h, gas, porosity, skips, full),
        };
        let gas = gas.map(|(mut g, law, t_ref)| {
            g.properties = PropertyLaw::from_name(&law).unwrap_or_default();
            g.t_ref = t_ref;
            g
        });
        let mut w = match kept.take() {
            Some(mut w) if !full => {
                let ctx = w.window.as_mut().expect("a window");
                ctx.porosity = porosity;
                w.receive_heat_rates();
                w
            }
            Some(_) | None if !full => {
                return Err("rank 0 kept windows this rank does not hold".into());
            }
            _ => {
                let ctx = WindowCtx::new(comm.clone(), traffic.clone(), porosity, None);
                let like = (skips, ContactPath::Auto, ForceIsa::Auto);
                DemSolver::hand_out(ctx, like, Which::HandOut)
            }
        };
        w.skips = skips;
        // Errors are found by every rank alike; rank 0 reports them.
        let r = w.advance_polled(h, gas.as_ref(), &|| None);
        if let (Ok(()), Some(g)) = (&r, &gas) {
            w.window_coupling(g, h);
        }
        w.collect(Which::MacroStep);
        kept = Some(w);
    }
}
