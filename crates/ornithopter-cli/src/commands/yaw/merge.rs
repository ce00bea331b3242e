//! `merge-shards` of the yaw-plane studies: the shards of `yaw reachable` and `yaw
//! montecarlo` back into the unsharded command's files, after checking every row against
//! the recorded settings and its own arithmetic and the scenario against what its file
//! and overrides give (docs/distributed.md). Rows are read by their column names
//! (`ReachCell::read_row`, `CellResult::read_row`).

use std::path::Path;

use anyhow::Result;
use ornithopter::studies::window::scenario::WindowScenario;
use ornithopter::studies::window::yaw_plane::SuccessMapOptions;

use super::*;

/// Refuses shards whose recorded scenario is not the one their scenario file and
/// overrides give.
fn rederive(set: &ShardSet) -> Result<()> {
    if let Some((sc, _)) = set.rederived_scenario()? {
        set.check_rederived("scenario", &serde_json::to_value(&sc)?)?;
    }
    Ok(())
}

/// The study's start cells, as many as the shards' rows.
fn starts(set: &ShardSet, sim: &WindowSim, grid_m: f64) -> Result<Vec<(f64, f64)>> {
    let starts = sim.start_cells(grid_m);
    anyhow::ensure!(
        starts.len() == set.rows.len(),
        "the shards hold {} cells but their settings give {}",
        set.rows.len(),
        starts.len()
    );
    Ok(starts)
}

/// Merges the shards of `yaw reachable` into exactly the unsharded command's files.
pub fn merge_reachable(set: &ShardSet, out: &Path) -> Result<()> {
    crate::output::require_ext(out, "csv", "--out")?;
    let scenario: WindowScenario = set.setting_as("scenario")?;
    let sim = WindowSim::new(&scenario)?;
    rederive(set)?;
    let grid: f64 = set.setting_as("grid_m")?;
    let starts = starts(set, &sim, grid)?;
    let mut cells = Vec::with_capacity(starts.len());
    for (i, row) in set.rows.iter().enumerate() {
        let c = ReachCell::read_row(&row.text, starts[i])
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        set.check_row(i, &rows::line(&c))?;
        c.check(&sim)
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        cells.push(c);
    }
    set.check_digests()?;
    println!("merged {} shards of `yaw reachable`", set.count);
    write_reachable(&sim, &cells, out)
}

/// Merges the shards of `yaw montecarlo` into exactly the unsharded command's files.
pub fn merge_montecarlo(set: &ShardSet, out: &Path) -> Result<()> {
    crate::output::require_ext(out, "csv", "--out")?;
    let scenario: WindowScenario = set.setting_as("scenario")?;
    let sim = WindowSim::new(&scenario)?;
    rederive(set)?;
    let opts = SuccessMapOptions {
        grid_m: set.setting_as("grid_m")?,
        trials: set.setting_as("trials")?,
        seed: set.setting_as("seed")?,
    };
    let starts = starts(set, &sim, opts.grid_m)?;
    let mut cells = Vec::with_capacity(starts.len());
    for (i, row) in set.rows.iter().enumerate() {
        let c = CellResult::read_row(&row.text, starts[i])
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        set.check_row(i, &rows::line(&c))?;
        c.check_counts(opts.trials)
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        cells.push(c);
    }
    set.check_digests()?;
    let files = figures::write_montecarlo(&sim, &cells, opts.grid_m, opts.trials, out)?;
    println!(
        "merged {} shards of `yaw montecarlo`: {} cells x {} trials: overall success {:.1} %",
        set.count,
        cells.len(),
        opts.trials,
        overall_pct(&cells)
    );
    crate::output::commit()?;
    println!("wrote {} and {}", out.display(), join_paths(&files));
    Ok(())
}
