//! The one Monte Carlo driver of the window studies, 2-D and 3-D: the success map over
//! start cells and the hand-launch protocol over given starts. Every launch is drawn in
//! index order from one seeded generator, whatever is selected, so a cell or a launch
//! is the same in every shard; the flights go in chunks over the rayon threads, so the
//! result does not depend on the thread count.

use rand::Rng;
use serde::Serialize;

use crate::studies::montecarlo::draw_samples;
use crate::studies::shard::Shard;
use crate::studies::window::station_loop::fly_in_chunks;

/// What a window study gives the driver.
pub trait WindowStudy: Sync {
    /// A nominal start: `(x, y)` in the yaw plane, `(x, y, z)` with altitude.
    type Start: Copy + Sync;
    /// One launch as flown.
    type Launch: Copy + Send + Sync;
    /// How a flight ended.
    type Outcome: StudyOutcome;
    /// The statistics of one map cell.
    type Cell: MapCell<Start = Self::Start>;
    /// The study's range of launch headings, rad.
    fn heading_range_rad(&self) -> (f64, f64);
    /// The nominal launch at `start` with heading `heading_rad` plus the scenario's
    /// launch noise drawn from `rng`.
    fn noisy_launch(
        &self,
        start: Self::Start,
        heading_rad: f64,
        rng: &mut rand_pcg::Pcg64,
    ) -> Self::Launch;
    /// Launches flown together in one chunk.
    fn chunk_size(&self) -> usize;
    /// Flies launches (each with its pixel-noise seed); the outcomes in order.
    fn fly_chunk(&self, launches: &[(Self::Launch, Option<u64>)]) -> Vec<Self::Outcome>;
}

/// What the driver reads of an outcome.
pub trait StudyOutcome: Copy + Send + Sync {
    /// Whether the flight went through the window.
    fn is_success(&self) -> bool;
    /// Index of its reason in the study's list of reasons.
    fn index(&self) -> usize;
}

/// The counts of one map cell.
pub trait MapCell: Send {
    /// The cell's nominal start.
    type Start;
    /// The cell before any trial.
    fn empty(start: Self::Start) -> Self;
    /// The cell's counts, for the driver to fill.
    fn counts(&mut self) -> CellCounts<'_>;
}

/// The counts of a map cell as the driver fills them.
pub struct CellCounts<'a> {
    /// Trials flown.
    pub trials: &'a mut u64,
    /// Trials that went through the window.
    pub successes: &'a mut u64,
    /// `successes / trials`.
    pub probability: &'a mut f64,
    /// Counts per outcome, by [`StudyOutcome::index`].
    pub outcome_counts: &'a mut [u64],
}

/// Which cells or launches a run flies (all are drawn in every case).
#[derive(Clone, Copy)]
pub enum Select<'a> {
    /// Every one.
    All,
    /// The ones whose index the shard owns.
    Shard(Shard),
    /// The ones whose index the function accepts.
    Only(&'a (dyn Fn(usize) -> bool + Sync)),
}

impl Select<'_> {
    /// Whether index `i` is flown.
    pub fn keeps(&self, i: usize) -> bool {
        match self {
            Select::All => true,
            Select::Shard(s) => s.owns(i as u64),
            Select::Only(f) => f(i),
        }
    }
}

/// Trials and seed of a success map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapOptions {
    /// Trials per cell.
    pub trials: u64,
    /// Seed.
    pub seed: u64,
}

/// One drawn Monte Carlo trial.
#[derive(Debug, Clone, Copy)]
struct Trial<L> {
    cell: usize,
    launch: L,
    noise_seed: u64,
}

/// The Monte Carlo success map (the report's Figure 4.5) on the selected cells of
/// `cells`: `trials` launches a cell with the heading uniform in the study's range plus
/// the launch noise, and pixel noise in flight. Returns each selected cell with its
/// index, in index order; a selected cell is listed even with no trials. A cell with
/// all its trials is the unit of a shard, and the shards' cells sorted by index are the
/// whole map's.
pub fn success_map<S: WindowStudy>(
    sim: &S,
    cells: &[S::Start],
    opts: &MapOptions,
    select: Select,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<(usize, S::Cell)> {
    let (h0, h1) = sim.heading_range_rad();
    let trials = opts.trials;
    let n = cells.len() as u64 * trials;
    let samples = draw_samples(
        n,
        opts.seed,
        |i, rng| {
            let cell = (i / trials) as usize;
            let heading = h0 + (h1 - h0) * rng.random::<f64>();
            Trial {
                cell,
                launch: sim.noisy_launch(cells[cell], heading, rng),
                noise_seed: rng.random::<u64>(),
            }
        },
        &|i| select.keeps((i / trials) as usize),
    );
    let flown = fly_in_chunks(
        &samples,
        sim.chunk_size(),
        |c| {
            let launches: Vec<_> = c
                .iter()
                .map(|(_, t)| (t.launch, Some(t.noise_seed)))
                .collect();
            sim.fly_chunk(&launches)
        },
        progress,
    );
    let mut out: Vec<Option<S::Cell>> = cells
        .iter()
        .enumerate()
        .map(|(i, &start)| select.keeps(i).then(|| S::Cell::empty(start)))
        .collect();
    for ((_, t), o) in samples.iter().zip(flown) {
        if let Some(c) = out[t.cell].as_mut() {
            let c = c.counts();
            *c.trials += 1;
            c.outcome_counts[o.index()] += 1;
            *c.successes += u64::from(o.is_success());
        }
    }
    out.into_iter()
        .enumerate()
        .filter_map(|(i, c)| c.map(|c| (i, c)))
        .map(|(i, mut c)| {
            let n = c.counts();
            *n.probability = *n.successes as f64 / (*n.trials).max(1) as f64;
            (i, c)
        })
        .collect()
}

/// One launch of a protocol batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProtocolTrial<L, O> {
    /// The launch flown (with noise).
    pub launch: L,
    /// Its outcome.
    pub outcome: O,
    /// Seed of its pixel-noise stream (to fly it again, e.g. to record it).
    pub noise_seed: u64,
}

/// A protocol launch of study `S`.
pub type StudyTrial<S> = ProtocolTrial<<S as WindowStudy>::Launch, <S as WindowStudy>::Outcome>;

/// The report's hand-launch protocol in simulation on the selected launches: nominal
/// launches facing the window (heading 0) at `starts` plus the launch noise, each with
/// its own noise stream. Returns each selected launch with its index, in index order.
pub fn protocol_trials<S: WindowStudy>(
    sim: &S,
    starts: &[S::Start],
    seed: u64,
    select: Select,
) -> Vec<(usize, StudyTrial<S>)> {
    let samples = draw_samples(
        starts.len() as u64,
        seed,
        |i, rng| {
            let launch = sim.noisy_launch(starts[i as usize], 0.0, rng);
            (launch, rng.random::<u64>())
        },
        &|i| select.keeps(i as usize),
    );
    let flown = fly_in_chunks(
        &samples,
        sim.chunk_size(),
        |c| {
            let launches: Vec<_> = c.iter().map(|(_, (l, s))| (*l, Some(*s))).collect();
            sim.fly_chunk(&launches)
        },
        &|_| {},
    );
    samples
        .into_iter()
        .zip(flown)
        .map(|((i, (launch, noise_seed)), outcome)| {
            let t = ProtocolTrial {
                launch,
                outcome,
                noise_seed,
            };
            (i as usize, t)
        })
        .collect()
}

/// The trials without their indices (for a run on [`Select::All`]).
pub fn without_index<T>(indexed: Vec<(usize, T)>) -> Vec<T> {
    indexed.into_iter().map(|(_, t)| t).collect()
}

/// Fraction of successes in a batch (0 for an empty one).
pub fn success_rate<L, O: StudyOutcome>(trials: &[ProtocolTrial<L, O>]) -> f64 {
    let n = trials.iter().filter(|t| t.outcome.is_success()).count();
    n as f64 / trials.len().max(1) as f64
}
