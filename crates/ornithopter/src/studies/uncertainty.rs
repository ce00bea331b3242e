//! Uncertainty propagation: from the wind-tunnel tables' per-cell
//! standard deviations to a band on the open-loop steady states of the report's
//! Figures 3.5 to 3.7. Method and assumptions: `docs/uncertainty.md`.
//!
//! 1. **Draw** `samples` perturbed raw table pairs from one `rand_pcg::Pcg64` seeded
//!    with the seed, in sample order (all of sample 0's numbers, then sample 1's, ...),
//!    before anything runs in parallel. Each cell value `v` of each channel becomes
//!    `v + sigma * z` with `z` standard normal and `sigma` the cell's standard error of
//!    the mean ([`Spread::Sem`], default) or its sample standard deviation
//!    ([`Spread::Std`]); `z` is drawn per cell and channel ([`Method::Independent`]) or
//!    once per table and channel ([`Method::Correlated`]: the whole surface moves
//!    together, in units of its own cells' sigma). With
//!    [`UncertaintyOptions::point_sigma`], three more normals per sample move the
//!    free-flight point the equilibrium shift pins (airspeed, angle of attack, pitch).
//! 2. **Rebuild** each effective model exactly as the nominal one is built:
//!    [`AeroModel::from_raw`] with the model's correction steps, body, interpolation and
//!    policies. Corrections computed from the table (the equilibrium shift) are computed
//!    again on the perturbed table, as a rebuild of the model from those measurements
//!    would. A perturbed pair the model refuses (implausible) is counted, not flown.
//! 3. **Fly** the nominal model and every perturbed one open loop at every duty from the
//!    report's initial condition for 15 s through [`fly_all`], the only function that
//!    flies, and take the steady state as the mean of the last 3 s
//!    ([`crate::studies::sweep::steady_state`], as `reproduce` does).
//! 4. **Trim** every model at every duty and count the passively stable trims: the
//!    nominal model by [`solve_trim`] (a scan of the grid, then Newton), the perturbed
//!    ones warm-started from the nominal's equilibria at the same duty
//!    ([`solve_trim_warm`]: the same Newton iteration and tolerance, falling back to the
//!    cold scan when no stable equilibrium is found that way).
//! 5. **Summarise** per duty: mean and 5 and 95 % quantiles of the steady airspeed,
//!    angle of attack and pitch over the flights that finished, settled and stayed in
//!    the grid; the flights that failed, did not settle or looked up outside the grid
//!    are counted, each in its own column, and left out of the band.
//!
//! Every result is a pure function of (model, duty); they are computed in parallel and
//! put back in job order, so the study gives the same bits on any number of threads
//! and for any order of execution.

use rand::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use crate::analysis::trim::find_equilibria;
use crate::analysis::trim::solve_trim;
use crate::analysis::trim::solve_trim_warm;
use crate::integrate::Integrator;
use crate::limits::human_count;
use crate::limits::MAX_UNCERTAINTY_SAMPLES;
use crate::limits::MAX_UNCERTAINTY_STEPS;
use crate::models::aero::AeroModel;
use crate::models::aero::Correction;
use crate::models::aero::CorrectionStep;
use crate::models::aero::RawAero;
use crate::models::sagittal::SagittalState;
use crate::models::Vehicle;
use crate::pipeline::uncertainty_files::TableUncertainty;
use crate::pipeline::LoadedModel;
use crate::random::gaussian;
use crate::sim::batch::BatchConfig;
use crate::sim::batch::BatchMath;
use crate::sim::batch::BatchVehicle;
use crate::sim::batch::SagittalBatch;
use crate::sim::batch::VehicleStatus;
use crate::sim::SimConfig;
use crate::studies::sweep::report_duties_pct;
use crate::studies::sweep::SteadyState;

/// How the cells' errors are related.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Every cell and channel has its own error (random measurement noise of each
    /// trial). Default.
    #[default]
    Independent,
    /// One standard normal per table and channel, scaled by each cell's sigma: the whole
    /// surface is too high or too low together (a calibration or mounting error shared
    /// by every trial of a campaign).
    Correlated,
}

impl Method {
    /// The name used on the command line and in summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Independent => "independent",
            Method::Correlated => "correlated",
        }
    }
}

/// Which column of the uncertainty tables is the sigma of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spread {
    /// The standard error of the mean (`*_sem_*` columns): how uncertain the tabulated
    /// mean is. Default: the tables hold means, and this is their uncertainty.
    #[default]
    Sem,
    /// The sample standard deviation of the loads within a trial's window (`*_std_*`
    /// columns): the spread of the instantaneous load, mostly the wing beat, far wider
    /// than the mean's uncertainty. A pessimistic bound.
    Std,
}

impl Spread {
    /// The name used on the command line and in summaries.
    pub fn as_str(self) -> &'static str {
        match self {
            Spread::Sem => "sem",
            Spread::Std => "std",
        }
    }
}

/// Settings of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UncertaintyOptions {
    /// Perturbed models, 1 to [`MAX_UNCERTAINTY_SAMPLES`]. Default 200.
    pub samples: u64,
    /// Seed of the one generator all perturbations come from. Default 2013.
    pub seed: u64,
    /// Independent cells or correlated surfaces. Default independent.
    pub method: Method,
    /// Standard error of the mean or sample standard deviation. Default the former.
    pub spread: Spread,
    /// Duty cycles flown, percent, each inside the model's duty grid. Default the
    /// report's seven, 70 to 100 % in 5 % steps (those of Figures 3.5 to 3.7 and of
    /// the free-flight table).
    pub duties_pct: Vec<f64>,
    /// Initial state of every flight. Default the report's (0.85 m/s level, 40 degrees
    /// pitch).
    pub initial: SagittalState,
    /// Flight settings. Default [`SimConfig::default`] (15 s, RK4 at 1 ms).
    pub sim: SimConfig,
    /// The steady state is the mean over this last part of each flight, s. Default 3.
    pub steady_window_s: f64,
    /// The batch engine's arithmetic. Default [`BatchMath::Auto`] (the SIMD path where
    /// the processor has it, within 1e-9 of the scalar loop; `Exact` is bit for bit).
    pub math: BatchMath,
    /// Standard deviation of the free-flight point the equilibrium shift pins,
    /// `[airspeed m/s, angle of attack rad, pitch rad]`. Each sample draws its own point
    /// (three normals after its table draws) and the shift is solved there, so the
    /// point's own uncertainty reaches the band at its duty. `None` (the default): every
    /// sample pins the nominal point, and the band at the shift's duty is zero-width by
    /// construction. [`crate::studies::uncertainty_request::UncertaintyRequest`] fills
    /// it from the free flights at the shift's duty.
    pub point_sigma: Option<[f64; 3]>,
}

impl Default for UncertaintyOptions {
    fn default() -> Self {
        Self {
            samples: 200,
            seed: 2013,
            method: Method::default(),
            spread: Spread::default(),
            duties_pct: report_duties_pct(),
            initial: SagittalState::report_initial(),
            sim: SimConfig::default(),
            steady_window_s: 3.0,
            math: BatchMath::Auto,
            point_sigma: None,
        }
    }
}

/// What makes a study impossible before it starts.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UncertaintyError {
    /// A setting is out of range or implies too much work.
    #[error("{0}")]
    InvalidSetting(String),
    /// The uncertainty tables do not fit the model.
    #[error("{0}")]
    Mismatch(String),
    /// A setting, named by `field` (`samples`), implies more than a limit allows.
    #[error("{field} {message}")]
    Budget {
        /// The setting.
        field: &'static str,
        /// Its value, what it implies, the limit and what to change.
        message: String,
    },
}

impl UncertaintyOptions {
    /// Integration steps the study implies: (samples + the nominal) x duties x steps
    /// per flight.
    pub fn total_steps(&self) -> f64 {
        let per_flight = (self.sim.duration_s / self.sim.integrator.sample_step_s()).round();
        (self.samples as f64 + 1.0) * self.duties_pct.len() as f64 * per_flight
    }

    /// Checks every setting against `model` and the limits before any work.
    pub fn check(&self, model: &Vehicle) -> Result<(), UncertaintyError> {
        let bad = |m: String| Err(UncertaintyError::InvalidSetting(m));
        if self.samples == 0 || self.samples > MAX_UNCERTAINTY_SAMPLES {
            return bad(format!(
                "samples must be 1 to {MAX_UNCERTAINTY_SAMPLES} (docs/limits.md), got {}",
                self.samples
            ));
        }
        self.sim
            .check(model, &self.initial)
            .map_err(|e| UncertaintyError::InvalidSetting(e.to_string()))?;
        if self.duties_pct.is_empty() {
            return bad("at least one duty cycle is needed".into());
        }
        let axis = &model.aero.table().axes()[0];
        for &d in &self.duties_pct {
            if !(d.is_finite() && d >= axis.min() && d <= axis.max()) {
                return bad(format!(
                    "duty {d} % is outside the model's duty grid, {} to {} %",
                    axis.min(),
                    axis.max()
                ));
            }
        }
        if !(self.steady_window_s.is_finite()
            && self.steady_window_s > 0.0
            && self.steady_window_s <= self.sim.duration_s)
        {
            return bad(format!(
                "steady_window_s must be positive and at most the flight's {} s, got {}",
                self.sim.duration_s, self.steady_window_s
            ));
        }
        let steps = self.total_steps();
        if steps > MAX_UNCERTAINTY_STEPS as f64 {
            return bad(format!(
                "{} samples (plus the nominal model) x {} duties x {} steps a flight = {} steps, above the limit of {} (docs/limits.md): lower the samples",
                self.samples,
                self.duties_pct.len(),
                human_count(steps / (self.samples as f64 + 1.0) / self.duties_pct.len() as f64),
                human_count(steps),
                human_count(MAX_UNCERTAINTY_STEPS as f64)
            ));
        }
        // Every model flies in one batch (RK4 only), and their tables must fit the
        // batch's layout: otherwise every flight would fail.
        if !matches!(self.sim.integrator, Integrator::Rk4 { .. }) {
            return bad(
                "the study flies on the batch engine, which integrates with RK4 only; give an RK4 integrator".into(),
            );
        }
        let max = crate::sim::batch::max_models(&model.aero, self.math)
            .map_err(|e| UncertaintyError::InvalidSetting(e.to_string()))?;
        if let Some(max) = max {
            if self.samples + 1 > max {
                return Err(UncertaintyError::Budget {
                    field: "samples",
                    message: format!(
                        "{}: the {} models (the samples and the nominal) take {} in the batch engine's table layout, above the limit of {} (limits::MAX_BATCH_TABLE_BYTES, docs/limits.md); lower the samples to at most {}",
                        self.samples,
                        self.samples + 1,
                        crate::limits::human_bytes(
                            (self.samples + 1) as f64
                                * crate::sim::batch::model_table_bytes(&model.aero)
                        ),
                        crate::limits::human_bytes(crate::limits::MAX_BATCH_TABLE_BYTES),
                        max.saturating_sub(1)
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The sigma of every cell, SI units, in table order.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSigmas {
    /// Closed-wing cells `[thrust N, lift N, moment N m]`.
    pub closed: Vec<[f64; 3]>,
    /// Flapping cells, same units.
    pub flapping: Vec<[f64; 3]>,
}

impl CellSigmas {
    /// The sigmas of `u` chosen by `spread`, checked against the sizes of `raw`.
    pub fn of(
        u: &TableUncertainty,
        spread: Spread,
        raw: &RawAero,
    ) -> Result<Self, UncertaintyError> {
        let pick = |c: &crate::pipeline::wind_tunnel::CellUncertainty| match spread {
            Spread::Sem => c.sem.clone(),
            Spread::Std => c.std.clone(),
        };
        let s = Self {
            closed: pick(&u.closed),
            flapping: pick(&u.flapping),
        };
        if s.closed.len() != raw.closed.values.len()
            || s.flapping.len() != raw.flapping.values.len()
        {
            return Err(UncertaintyError::Mismatch(format!(
                "the uncertainty tables have {} closed-wing and {} flapping cells; the model's tables have {} and {}",
                s.closed.len(),
                s.flapping.len(),
                raw.closed.values.len(),
                raw.flapping.values.len()
            )));
        }
        if s.closed
            .iter()
            .chain(&s.flapping)
            .flatten()
            .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(UncertaintyError::Mismatch(
                "every sigma must be finite and non-negative".into(),
            ));
        }
        Ok(s)
    }
}

/// One perturbed pair of raw tables, drawn from `rng` (see the module documentation for
/// the order of the draws). With every sigma zero the result equals `raw` bit for bit.
pub fn perturb(
    raw: &RawAero,
    sig: &CellSigmas,
    method: Method,
    rng: &mut rand_pcg::Pcg64,
) -> RawAero {
    let mut out = raw.clone();
    match method {
        Method::Independent => {
            for (v, s) in out.closed.values.iter_mut().zip(&sig.closed) {
                for c in 0..3 {
                    v[c] += s[c] * gaussian(rng);
                }
            }
            for (v, s) in out.flapping.values.iter_mut().zip(&sig.flapping) {
                for c in 0..3 {
                    v[c] += s[c] * gaussian(rng);
                }
            }
        }
        Method::Correlated => {
            let zc: [f64; 3] = std::array::from_fn(|_| gaussian(rng));
            let zf: [f64; 3] = std::array::from_fn(|_| gaussian(rng));
            for (v, s) in out.closed.values.iter_mut().zip(&sig.closed) {
                for c in 0..3 {
                    v[c] += s[c] * zc[c];
                }
            }
            for (v, s) in out.flapping.values.iter_mut().zip(&sig.flapping) {
                for c in 0..3 {
                    v[c] += s[c] * zf[c];
                }
            }
        }
    }
    out
}

/// The correction steps with every equilibrium shift's free-flight point drawn from
/// `N(point, sd)` (`sd`: airspeed m/s, angle of attack rad, pitch rad; three normals from
/// `rng`, drawn even when the model has no shift, so the stream does not depend on it).
pub fn shifted_point(
    steps: &[CorrectionStep],
    sd: [f64; 3],
    rng: &mut rand_pcg::Pcg64,
) -> Vec<CorrectionStep> {
    let z: [f64; 3] = std::array::from_fn(|_| gaussian(rng));
    steps
        .iter()
        .map(|s| {
            let mut s = s.clone();
            if let Correction::EquilibriumShift {
                airspeed_mps,
                aoa_rad,
                pitch_rad,
                ..
            } = &mut s.correction
            {
                *airspeed_mps += sd[0] * z[0];
                *aoa_rad += sd[1] * z[1];
                *pitch_rad += sd[2] * z[2];
            }
            s
        })
        .collect()
}

/// How one open-loop flight ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightEnd {
    /// Mean state over the last `steady_window_s`; `None` when the flight failed.
    pub steady: Option<SteadyState>,
    /// The final state; `None` when the flight failed.
    pub final_state: Option<SagittalState>,
    /// Look-ups outside the model's grid over the flight (every RK4 stage counts).
    pub out_of_grid_lookups: u64,
    /// Why the flight failed (diverged, integrator error), if it did.
    pub failure: Option<String>,
}

/// Flies every job `(model index into models, duty_pct)` open loop from `initial` under
/// `cfg` and returns how each ended, in job order. The one place this study flies: the
/// batch engine ([`crate::sim::batch::SagittalBatch`], one vehicle a job, each pointing
/// at its perturbed model) with the arithmetic `math` (the default picks the SIMD path;
/// [`BatchMath::Exact`] is bit for bit the scalar [`crate::sim::simulate`]). The steady
/// state is accumulated over the last `steady_window_s` from the same samples
/// `simulate` would record (every `cfg.record_every_s`, plus the final state), so no
/// trajectory is kept. A vehicle's result does not depend on the others in the batch,
/// the threads or the order of the jobs.
pub fn fly_all(
    models: &[Vehicle],
    jobs: &[(usize, f64)],
    initial: SagittalState,
    cfg: &SimConfig,
    steady_window_s: f64,
    math: BatchMath,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<FlightEnd> {
    let n = jobs.len();
    let fail_all = |why: String| -> Vec<FlightEnd> {
        progress(n as u64);
        (0..n)
            .map(|_| FlightEnd {
                steady: None,
                final_state: None,
                out_of_grid_lookups: 0,
                failure: Some(why.clone()),
            })
            .collect()
    };
    let Integrator::Rk4 { step_s: h } = cfg.integrator else {
        return fail_all("the batch engine integrates with RK4 only".into());
    };
    if n == 0 {
        return Vec::new();
    }
    let vehicles: Vec<BatchVehicle> = jobs
        .iter()
        .map(|&(m, duty_pct)| BatchVehicle::new(m, duty_pct, initial))
        .collect();
    let threads = rayon::current_num_threads().clamp(1, crate::limits::MAX_THREADS);
    let bcfg = BatchConfig {
        duration_s: cfg.duration_s,
        step_s: h,
        threads,
        chunk_size: balanced_chunk(n, threads),
        math,
        max_airspeed_mps: cfg.max_airspeed_mps,
        max_pitch_rate_radps: cfg.max_pitch_rate_radps,
        ..BatchConfig::default()
    };
    let mut batch = match SagittalBatch::new(models, &vehicles, &bcfg) {
        Ok(b) => b,
        Err(e) => return fail_all(e.to_string()),
    };
    // The samples `simulate` records: every `record` steps from 0, and the final state;
    // their times computed as `simulate` computes them, so the window holds the same ones.
    let n_steps = (cfg.duration_s / h).round() as u64;
    let record = ((cfg.record_every_s / h).round() as u64).max(1);
    let t_end = (n_steps - 1) as f64 * h + h;
    let mut sample_steps: Vec<u64> = (0..n_steps)
        .step_by(record as usize)
        .filter(|&k| k as f64 * h >= t_end - steady_window_s)
        .collect();
    sample_steps.push(n_steps);
    let mut acc = vec![Window::default(); n];
    let mut done_steps = 0;
    let every = (sample_steps.len() / 20).max(1);
    for (j, &k) in sample_steps.iter().enumerate() {
        if let Err(e) = batch.step(k - done_steps) {
            return fail_all(e.to_string());
        }
        done_steps = k;
        // Each window is its own sum, so the threads split them without changing a bit;
        // one thread here cost as much as a sixth of the flights' wall time at the end.
        let b = &batch;
        acc.par_iter_mut()
            .with_min_len(512)
            .enumerate()
            .for_each(|(i, w)| w.add(&b.state(i)));
        if j % every == 0 {
            progress((n as f64 * k as f64 / n_steps as f64) as u64);
        }
    }
    progress(n as u64);
    let oog = batch.out_of_grid_lookups();
    (0..n)
        .map(|i| match batch.status(i) {
            VehicleStatus::Ok => FlightEnd {
                steady: acc[i].steady(),
                final_state: Some(batch.state(i)),
                out_of_grid_lookups: oog[i],
                failure: if acc[i].count < 2 {
                    Some("the flight is shorter than the steady-state window".into())
                } else {
                    None
                },
            },
            ref st => FlightEnd {
                steady: None,
                final_state: None,
                out_of_grid_lookups: oog[i],
                failure: Some(format!(
                    "{} at t = {:.3} s",
                    st.as_str(),
                    st.event_t_s().unwrap_or(f64::NAN)
                )),
            },
        })
        .collect()
}

/// A chunk size for `n` vehicles on `threads` threads: about eight chunks a thread, a
/// whole number of the kernel's 64-vehicle blocks, so the threads finish together (the
/// engine's default of 1,024 cuts the study's 7,007 vehicles into seven chunks, four on
/// one thread and three on the other). The engine's results do not depend on it.
fn balanced_chunk(n: usize, threads: usize) -> usize {
    let per = n.div_ceil(threads * 8).max(1);
    (per.div_ceil(64) * 64).min(crate::limits::MAX_BATCH_VEHICLES)
}

/// The passive stability of every model's trim at every duty, model-major (as the
/// study's jobs): `None` where there is no trim. Model 0 (the nominal) is trimmed cold
/// ([`solve_trim`], a scan of the grid); every other model is warm-started from the
/// nominal's equilibria at the same duty ([`solve_trim_warm`], which falls back to the
/// cold scan when it finds no stable equilibrium), about 300 times fewer look-ups. Each
/// result is a pure function of (model, duty, nominal), so it is the same on any number
/// of threads.
fn trim_stability(vehicles: &[Vehicle], duties: &[f64]) -> Vec<Option<bool>> {
    let starts: Vec<Vec<(f64, f64)>> = duties
        .par_iter()
        .map(|&d| {
            find_equilibria(&vehicles[0], d)
                .iter()
                .map(|p| (p.aoa_rad, p.airspeed_mps))
                .collect()
        })
        .collect();
    let nd = duties.len();
    (0..vehicles.len() * nd)
        .into_par_iter()
        .map(|j| {
            let (m, k) = (j / nd, j % nd);
            let t = if m == 0 {
                solve_trim(&vehicles[0], duties[k])
            } else {
                solve_trim_warm(&vehicles[m], duties[k], &starts[k])
            };
            t.ok().map(|t| t.passively_stable)
        })
        .collect()
}

/// Running sums of the steady-state window of one flight ([`steady_state`]'s means and
/// spreads, without keeping the samples).
#[derive(Debug, Clone, Copy)]
struct Window {
    count: u64,
    airspeed: f64,
    aoa: f64,
    pitch: f64,
    flight_path: f64,
    airspeed_range: (f64, f64),
    pitch_range: (f64, f64),
}

impl Default for Window {
    fn default() -> Self {
        Self {
            count: 0,
            airspeed: 0.0,
            aoa: 0.0,
            pitch: 0.0,
            flight_path: 0.0,
            airspeed_range: (f64::INFINITY, f64::NEG_INFINITY),
            pitch_range: (f64::INFINITY, f64::NEG_INFINITY),
        }
    }
}

impl Window {
    fn add(&mut self, s: &SagittalState) {
        let v = s.airspeed_mps();
        self.count += 1;
        self.airspeed += v;
        self.aoa += s.aoa_rad();
        self.pitch += s.theta_rad;
        self.flight_path += s.flight_path_rad();
        self.airspeed_range = (self.airspeed_range.0.min(v), self.airspeed_range.1.max(v));
        self.pitch_range = (
            self.pitch_range.0.min(s.theta_rad),
            self.pitch_range.1.max(s.theta_rad),
        );
    }

    fn steady(&self) -> Option<SteadyState> {
        if self.count < 2 {
            return None;
        }
        let n = self.count as f64;
        let airspeed_spread_mps = self.airspeed_range.1 - self.airspeed_range.0;
        let pitch_spread_rad = self.pitch_range.1 - self.pitch_range.0;
        Some(SteadyState::from_means(
            self.airspeed / n,
            self.aoa / n,
            self.pitch / n,
            self.flight_path / n,
            airspeed_spread_mps,
            pitch_spread_rad,
        ))
    }
}

/// Mean and 5 to 95 % band of one quantity at one duty, SI units (m/s or rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Mean over the flights in the band's population (NaN when there are none): see
    /// [`DutyUncertainty::in_band`].
    pub mean: f64,
    /// 5 % quantile (linear interpolation between order statistics, as numpy's default).
    pub p05: f64,
    /// 95 % quantile.
    pub p95: f64,
    /// The nominal model's value (NaN when its flight failed).
    pub nominal: f64,
}

/// The `q` quantile of sorted `v` (numpy's default, "linear"); NaN for an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q;
            let (lo, frac) = (h.floor() as usize, h - h.floor());
            if lo + 1 >= n {
                sorted[n - 1]
            } else {
                sorted[lo] + frac * (sorted[lo + 1] - sorted[lo])
            }
        }
    }
}

fn band(values: &[f64], nominal: f64) -> Band {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let mean = if v.is_empty() {
        f64::NAN
    } else {
        values.iter().sum::<f64>() / values.len() as f64
    };
    Band {
        mean,
        p05: quantile(&v, 0.05),
        p95: quantile(&v, 0.95),
        nominal,
    }
}

/// The study's result at one duty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DutyUncertainty {
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// Steady airspeed, m/s.
    pub airspeed_mps: Band,
    /// Steady angle of attack, rad.
    pub aoa_rad: Band,
    /// Steady pitch, rad.
    pub pitch_rad: Band,
    /// Perturbed models drawn (the study's samples).
    pub samples: u64,
    /// Samples whose perturbed tables the model refused, so nothing was flown.
    pub models_rejected: u64,
    /// Flights that finished the 15 s.
    pub finished: u64,
    /// Finished flights that settled without a look-up outside the grid: the band's
    /// population.
    pub in_band: u64,
    /// Flights that failed (diverged, integrator error): not in the band.
    pub failed: u64,
    /// Finished flights whose last 3 s were not steady (airspeed spread 0.02 m/s or
    /// pitch spread 0.5 degrees or more, e.g. a vehicle looping): no steady state, so
    /// not in the band.
    pub unsettled: u64,
    /// Finished flights with at least one look-up outside the grid, where the tables
    /// only repeat their edge values: not in the band.
    pub out_of_grid: u64,
    /// Perturbed models with a trim at this duty.
    pub trims_found: u64,
    /// Perturbed models whose trim is passively stable.
    pub stable: u64,
    /// `stable / samples`: the probability that the trim exists and is passively
    /// stable (a sample without a trim, or refused, counts as not stable).
    pub stable_probability: f64,
    /// Whether the nominal model's trim is passively stable (`None`: no trim).
    pub nominal_stable: Option<bool>,
}

/// One perturbed flight, for the per-flight table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleFlight {
    /// Sample index, 0-based in draw order.
    pub sample: u64,
    /// Duty cycle, percent.
    pub duty_pct: f64,
    /// How the flight ended (`None`: the perturbed model was refused, nothing flown).
    pub end: Option<FlightEnd>,
    /// The trim's passive stability (`None`: no trim or no model).
    pub trim_stable: Option<bool>,
}

/// A finished study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UncertaintyResult {
    /// Per duty, in the order of the options' duties.
    pub duties: Vec<DutyUncertainty>,
    /// Every flight, sample-major.
    pub flights: Vec<SampleFlight>,
    /// The nominal model's flight at each duty.
    pub nominal: Vec<FlightEnd>,
    /// Samples whose perturbed tables the model refused, with the reason.
    pub rejected: Vec<(u64, String)>,
}

/// Runs the study on `model` with its tables' uncertainty `u`. `progress` receives the
/// finished flights (of `(samples + 1) x duties`) as [`fly_all`] reports them.
pub fn run_uncertainty(
    model: &LoadedModel,
    u: &TableUncertainty,
    opts: &UncertaintyOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<UncertaintyResult, UncertaintyError> {
    let nominal = Vehicle {
        body: model.body,
        aero: model.aero.clone(),
    };
    opts.check(&nominal)?;
    let raw = model.raw.as_ref().ok_or_else(|| {
        UncertaintyError::Mismatch(
            "the model has no raw tables (it is an effective table): nothing to perturb".into(),
        )
    })?;
    let sig = CellSigmas::of(u, opts.spread, raw)?;

    // Every random number is drawn here, in sample order, before any parallel work.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(opts.seed);
    let raws: Vec<(RawAero, Option<Vec<CorrectionStep>>)> = (0..opts.samples)
        .map(|_| {
            let r = perturb(raw, &sig, opts.method, &mut rng);
            let c = opts
                .point_sigma
                .map(|sd| shifted_point(&model.corrections, sd, &mut rng));
            (r, c)
        })
        .collect();
    let built: Vec<Result<AeroModel, String>> = raws
        .par_iter()
        .map(|(r, c)| {
            AeroModel::from_raw(
                r,
                c.as_deref().unwrap_or(&model.corrections),
                &model.body,
                model.interpolation,
                model.policies,
            )
            .map_err(|e| e.to_string())
        })
        .collect();
    drop(raws);
    let mut vehicles = vec![nominal];
    let mut index_of: Vec<Option<usize>> = Vec::with_capacity(built.len());
    let mut rejected = Vec::new();
    for (i, b) in built.into_iter().enumerate() {
        match b {
            Ok(aero) => {
                index_of.push(Some(vehicles.len()));
                vehicles.push(Vehicle {
                    body: model.body,
                    aero,
                });
            }
            Err(e) => {
                index_of.push(None);
                rejected.push((i as u64, e));
            }
        }
    }
    let duties = &opts.duties_pct;
    let jobs: Vec<(usize, f64)> = (0..vehicles.len())
        .flat_map(|m| duties.iter().map(move |&d| (m, d)))
        .collect();
    let ends = fly_all(
        &vehicles,
        &jobs,
        opts.initial,
        &opts.sim,
        opts.steady_window_s,
        opts.math,
        progress,
    );
    let stable = trim_stability(&vehicles, duties);
    let nd = duties.len();
    let nominal_ends: Vec<FlightEnd> = ends[..nd].to_vec();

    let mut flights = Vec::with_capacity(index_of.len() * nd);
    for (s, idx) in index_of.iter().enumerate() {
        for (k, &d) in duties.iter().enumerate() {
            flights.push(SampleFlight {
                sample: s as u64,
                duty_pct: d,
                end: idx.map(|m| ends[m * nd + k].clone()),
                trim_stable: idx.and_then(|m| stable[m * nd + k]),
            });
        }
    }
    let per_duty = duties
        .iter()
        .enumerate()
        .map(|(k, &d)| {
            let at: Vec<&SampleFlight> = flights.iter().skip(k).step_by(nd).collect();
            let fin: Vec<(&FlightEnd, &SteadyState)> = at
                .iter()
                .filter_map(|f| f.end.as_ref())
                .filter_map(|e| e.steady.as_ref().map(|s| (e, s)))
                .collect();
            let kept: Vec<&SteadyState> = fin
                .iter()
                .filter(|(e, s)| s.settled && e.out_of_grid_lookups == 0)
                .map(|(_, s)| *s)
                .collect();
            let col = |f: fn(&SteadyState) -> f64| kept.iter().map(|s| f(s)).collect::<Vec<_>>();
            let nom = nominal_ends[k].steady;
            let nomv = |f: fn(&SteadyState) -> f64| nom.as_ref().map_or(f64::NAN, f);
            let flown = at.iter().filter(|f| f.end.is_some()).count() as u64;
            let stable_n = at.iter().filter(|f| f.trim_stable == Some(true)).count() as u64;
            DutyUncertainty {
                duty_pct: d,
                airspeed_mps: band(&col(|s| s.airspeed_mps), nomv(|s| s.airspeed_mps)),
                aoa_rad: band(&col(|s| s.aoa_rad), nomv(|s| s.aoa_rad)),
                pitch_rad: band(&col(|s| s.pitch_rad), nomv(|s| s.pitch_rad)),
                samples: opts.samples,
                models_rejected: opts.samples - flown,
                finished: fin.len() as u64,
                in_band: kept.len() as u64,
                failed: flown - fin.len() as u64,
                unsettled: fin.iter().filter(|(_, s)| !s.settled).count() as u64,
                out_of_grid: fin
                    .iter()
                    .filter(|(e, _)| e.out_of_grid_lookups > 0)
                    .count() as u64,
                trims_found: at.iter().filter(|f| f.trim_stable.is_some()).count() as u64,
                stable: stable_n,
                stable_probability: stable_n as f64 / opts.samples as f64,
                nominal_stable: stable[k],
            }
        })
        .collect();
    Ok(UncertaintyResult {
        duties: per_duty,
        flights,
        nominal: nominal_ends,
        rejected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::io::BUNDLED_MODEL;
    use crate::pipeline::load_model;
    use crate::pipeline::uncertainty_files::load_table_uncertainty;
    use crate::studies::sweep::open_loop_sweep;
    use std::path::Path;

    fn bundled() -> (LoadedModel, TableUncertainty) {
        let m = load_model(Path::new(BUNDLED_MODEL)).unwrap();
        let u = load_table_uncertainty(&m).unwrap();
        (m, u)
    }

    fn small(samples: u64, duties: Vec<f64>) -> UncertaintyOptions {
        UncertaintyOptions {
            samples,
            seed: 7,
            duties_pct: duties,
            ..UncertaintyOptions::default()
        }
    }

    #[test]
    fn val_results_identical_on_one_and_two_threads() {
        let (m, u) = bundled();
        let opts = small(5, vec![70.0, 100.0]);
        let run = |n: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
                .install(|| run_uncertainty(&m, &u, &opts, &|_| {}).unwrap())
        };
        let (a, b) = (run(1), run(2));
        // Debug prints every float exactly (and tells -0 from 0, NaN from NaN).
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert!(a.duties.iter().all(|d| d.in_band == 5), "{:?}", a.duties);
        assert_eq!(a.flights.len(), 10);
    }

    #[test]
    fn val_warm_trims_are_the_cold_trims_on_perturbed_tables() {
        let (m, u) = bundled();
        let raw = m.raw.as_ref().unwrap();
        let nominal = Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        };
        let duties = report_duties_pct();
        let starts: Vec<Vec<(f64, f64)>> = duties
            .iter()
            .map(|&d| {
                find_equilibria(&nominal, d)
                    .iter()
                    .map(|p| (p.aoa_rad, p.airspeed_mps))
                    .collect()
            })
            .collect();
        assert!(starts.iter().all(|s| !s.is_empty()), "{starts:?}");
        let (mut compared, mut stable, mut largest) = (0, 0, 0.0f64);
        // The standard deviations are far wider than the mean's errors: a hard case.
        for (spread, method) in [
            (Spread::Sem, Method::Independent),
            (Spread::Std, Method::Independent),
            (Spread::Std, Method::Correlated),
        ] {
            let sig = CellSigmas::of(&u, spread, raw).unwrap();
            let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
            for _ in 0..25 {
                let p = perturb(raw, &sig, method, &mut rng);
                let Ok(aero) =
                    AeroModel::from_raw(&p, &m.corrections, &m.body, m.interpolation, m.policies)
                else {
                    continue;
                };
                let v = Vehicle { body: m.body, aero };
                for (k, &d) in duties.iter().enumerate() {
                    let cold = solve_trim(&v, d);
                    let warm = solve_trim_warm(&v, d, &starts[k]);
                    match (&cold, &warm) {
                        (Ok(c), Ok(w)) => {
                            assert_eq!(c.passively_stable, w.passively_stable, "{spread:?} {d} %");
                            let diff = (c.aoa_rad - w.aoa_rad)
                                .abs()
                                .max((c.airspeed_mps - w.airspeed_mps).abs());
                            assert!(
                                diff < 1e-9,
                                "{spread:?} {method:?} {d} %: cold {c:?}, warm {w:?}"
                            );
                            assert!(w.residual < 1e-9);
                            largest = largest.max(diff);
                            compared += 1;
                            stable += c.passively_stable as u32;
                        }
                        (Err(_), Err(_)) => compared += 1,
                        _ => panic!("{spread:?} {method:?} {d} %: cold {cold:?}, warm {warm:?}"),
                    }
                }
            }
        }
        assert!(compared >= 400 && stable >= 300, "{compared} {stable}");
        eprintln!("{compared} trims compared, {stable} stable, largest difference {largest:e}");
    }

    #[test]
    fn val_fly_all_results_do_not_depend_on_the_order_of_the_jobs() {
        let (m, _) = bundled();
        let v = Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        };
        let models = vec![v.clone(), v];
        let jobs = vec![(0, 70.0), (1, 85.0), (0, 100.0), (1, 70.0)];
        let cfg = SimConfig {
            duration_s: 5.0,
            ..SimConfig::default()
        };
        let ini = SagittalState::report_initial();
        let a = fly_all(&models, &jobs, ini, &cfg, 3.0, BatchMath::Auto, &|_| {});
        let rev: Vec<(usize, f64)> = jobs.iter().rev().copied().collect();
        let mut b = fly_all(&models, &rev, ini, &cfg, 3.0, BatchMath::Auto, &|_| {});
        b.reverse();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        // The same model twice gives the same bits.
        assert_eq!(format!("{:?}", a[0]), format!("{:?}", a[3]));
    }

    #[test]
    fn val_zero_std_gives_exactly_the_nominal_steady_state() {
        let (m, mut u) = bundled();
        for c in [&mut u.closed, &mut u.flapping] {
            for v in c.sem.iter_mut().chain(c.std.iter_mut()) {
                *v = [0.0; 3];
            }
        }
        let duties = vec![75.0, 90.0];
        // The exact arithmetic is the scalar loop's bit for bit.
        let opts = UncertaintyOptions {
            math: BatchMath::Exact,
            ..small(3, duties.clone())
        };
        let r = run_uncertainty(&m, &u, &opts, &|_| {}).unwrap();
        let nominal = Vehicle {
            body: m.body,
            aero: m.aero.clone(),
        };
        let sweep = open_loop_sweep(&nominal, &duties, opts.initial, &opts.sim).unwrap();
        for (k, d) in r.duties.iter().enumerate() {
            let s = sweep[k].steady;
            for (b, want) in [
                (d.airspeed_mps, s.airspeed_mps),
                (d.aoa_rad, s.aoa_rad),
                (d.pitch_rad, s.pitch_rad),
            ] {
                assert_eq!(b.nominal.to_bits(), want.to_bits());
                assert_eq!(b.p05.to_bits(), want.to_bits());
                assert_eq!(b.p95.to_bits(), want.to_bits());
            }
            assert_eq!((d.finished, d.in_band), (3, 3));
        }
    }

    #[test]
    fn val_a_drawn_free_flight_point_widens_the_band_at_its_duty() {
        let (m, mut u) = bundled();
        for c in [&mut u.closed, &mut u.flapping] {
            for v in c.sem.iter_mut().chain(c.std.iter_mut()) {
                *v = [0.0; 3];
            }
        }
        // Exact tables: without the point's spread the band at 85 % has no width; with
        // it, the steady state follows the drawn point.
        let pinned = run_uncertainty(&m, &u, &small(20, vec![85.0]), &|_| {}).unwrap();
        let a = pinned.duties[0].airspeed_mps;
        assert!(a.p95 - a.p05 < 1e-6, "{a:?}");
        let sd = [0.01, 0.5_f64.to_radians(), 0.5_f64.to_radians()];
        let opts = UncertaintyOptions {
            point_sigma: Some(sd),
            ..small(20, vec![85.0])
        };
        let drawn = run_uncertainty(&m, &u, &opts, &|_| {}).unwrap();
        let d = &drawn.duties[0];
        let width = d.airspeed_mps.p95 - d.airspeed_mps.p05;
        // 5-95 % of a normal is 3.3 sd wide; 20 samples give a rough estimate.
        assert!(width > 1.5 * sd[0] && width < 6.0 * sd[0], "{width}");
        assert!((d.pitch_rad.p95 - d.pitch_rad.p05) > 1.5 * sd[2]);
        assert_eq!(d.in_band, 20);
    }

    #[test]
    fn the_point_is_drawn_after_the_tables_and_moves_only_the_shift() {
        let (m, _) = bundled();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let steps = shifted_point(&m.corrections, [0.0; 3], &mut rng);
        assert_eq!(steps, m.corrections);
        let steps = shifted_point(&m.corrections, [0.1, 0.0, 0.0], &mut rng);
        let moved: Vec<bool> = steps
            .iter()
            .zip(&m.corrections)
            .map(|(a, b)| a != b)
            .collect();
        assert_eq!(
            moved,
            m.corrections
                .iter()
                .map(|c| matches!(c.correction, Correction::EquilibriumShift { .. }))
                .collect::<Vec<_>>()
        );
    }

    #[test]
    fn val_perturbation_has_the_tables_sigma_per_cell() {
        let (m, u) = bundled();
        let raw = m.raw.as_ref().unwrap();
        let sig = CellSigmas::of(&u, Spread::Std, raw).unwrap();
        let n = 4000;
        for method in [Method::Independent, Method::Correlated] {
            let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
            let mut sum = vec![[0.0f64; 3]; raw.flapping.values.len()];
            let mut sq = sum.clone();
            let mut csum = vec![[0.0f64; 3]; raw.closed.values.len()];
            let mut csq = csum.clone();
            for _ in 0..n {
                let p = perturb(raw, &sig, method, &mut rng);
                for (i, (a, b)) in p
                    .flapping
                    .values
                    .iter()
                    .zip(&raw.flapping.values)
                    .enumerate()
                {
                    for c in 0..3 {
                        sum[i][c] += a[c] - b[c];
                        sq[i][c] += (a[c] - b[c]).powi(2);
                    }
                }
                for (i, (a, b)) in p.closed.values.iter().zip(&raw.closed.values).enumerate() {
                    for c in 0..3 {
                        csum[i][c] += a[c] - b[c];
                        csq[i][c] += (a[c] - b[c]).powi(2);
                    }
                }
            }
            // The sample std of n normal draws has a relative standard error of
            // 1/sqrt(2(n-1)) = 1.1 %; 5 of those is 5.6 %. The mean's standard error is
            // sigma/sqrt(n) = 1.6 % of sigma; 5 of those is 8 %.
            let check = |s: &[[f64; 3]], q: &[[f64; 3]], want: &[[f64; 3]]| {
                for i in 0..want.len() {
                    for c in 0..3 {
                        let mean = s[i][c] / n as f64;
                        let sd = ((q[i][c] - n as f64 * mean * mean) / (n as f64 - 1.0)).sqrt();
                        let w = want[i][c];
                        assert!(
                            (sd / w - 1.0).abs() < 5.0 / (2.0 * (n as f64 - 1.0)).sqrt(),
                            "{method:?} cell {i} channel {c}: sample std {sd}, table {w}"
                        );
                        assert!(
                            mean.abs() < 5.0 * w / (n as f64).sqrt(),
                            "{method:?} cell {i} channel {c}: mean {mean}"
                        );
                    }
                }
            };
            check(&sum, &sq, &sig.flapping);
            check(&csum, &csq, &sig.closed);
        }
    }

    #[test]
    fn val_correlated_surfaces_move_every_cell_with_one_draw() {
        let (m, u) = bundled();
        let raw = m.raw.as_ref().unwrap();
        let sig = CellSigmas::of(&u, Spread::Std, raw).unwrap();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let p = perturb(raw, &sig, Method::Correlated, &mut rng);
        let z: Vec<f64> = p
            .closed
            .values
            .iter()
            .zip(&raw.closed.values)
            .zip(&sig.closed)
            .map(|((a, b), s)| (a[0] - b[0]) / s[0])
            .collect();
        assert!(z
            .iter()
            .all(|v| (v - z[0]).abs() < 1e-9 * z[0].abs().max(1.0)));
    }

    #[test]
    fn val_band_contains_the_nominal_and_counts_add_up() {
        let (m, u) = bundled();
        let opts = small(40, report_duties_pct());
        let r = run_uncertainty(&m, &u, &opts, &|_| {}).unwrap();
        assert_eq!(r.flights.len(), 40 * 7);
        for d in &r.duties {
            assert_eq!(d.finished + d.failed + d.models_rejected, d.samples);
            assert!(d.in_band + d.unsettled + d.out_of_grid >= d.finished);
            assert!(d.in_band <= d.finished);
            for (name, b) in [
                ("airspeed", d.airspeed_mps),
                ("aoa", d.aoa_rad),
                ("pitch", d.pitch_rad),
            ] {
                assert!(
                    b.p05 <= b.nominal && b.nominal <= b.p95,
                    "{} %: {name} nominal {} outside [{}, {}]",
                    d.duty_pct,
                    b.nominal,
                    b.p05,
                    b.p95
                );
                assert!(b.p05 < b.p95, "{} %: {name} band has no width", d.duty_pct);
            }
            assert!((0.0..=1.0).contains(&d.stable_probability));
        }
    }

    #[test]
    fn regress_hostile_settings_are_refused_before_work() {
        let (m, u) = bundled();
        for opts in [
            small(0, vec![80.0]),
            small(MAX_UNCERTAINTY_SAMPLES + 1, vec![80.0]),
            small(2, vec![]),
            small(2, vec![f64::NAN]),
            small(2, vec![120.0]),
            UncertaintyOptions {
                steady_window_s: 100.0,
                ..small(2, vec![80.0])
            },
            UncertaintyOptions {
                sim: SimConfig {
                    duration_s: 300.0,
                    ..SimConfig::default()
                },
                ..small(MAX_UNCERTAINTY_SAMPLES, vec![80.0])
            },
        ] {
            let called = std::sync::atomic::AtomicU64::new(0);
            let e = run_uncertainty(&m, &u, &opts, &|_| {
                called.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            });
            assert!(
                matches!(e, Err(UncertaintyError::InvalidSetting(_))),
                "{e:?}"
            );
            assert_eq!(called.load(std::sync::atomic::Ordering::Relaxed), 0);
        }
    }
}
