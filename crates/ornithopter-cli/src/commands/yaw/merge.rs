//! `merge-shards` of the yaw-plane studies: the shards of `yaw reachable` and `yaw
//! montecarlo` back into the unsharded command's files. The recorded settings are the
//! study's request, which rebuilds the study the shards flew; every row is checked
//! against it and its own arithmetic, and the scenario against what its file and
//! overrides give (docs/distributed.md). Rows are read by their column names
//! (`ReachCell::read_row`, `CellResult::read_row`).

use std::path::Path;

use anyhow::Result;
use ornithopter::formats::io::sidecar_path;

use super::*;

/// The shards' settings as the study's request, checked: a sidecar of another layout
/// (a key missing or unknown) or a setting the study refuses names the first shard's
/// sidecar (the settings are alike in every shard).
fn request<R: serde::de::DeserializeOwned, S>(
    set: &ShardSet,
    shards: &[PathBuf],
    check: impl FnOnce(R) -> Result<S, YawRequestError>,
) -> Result<S> {
    let side = shards.first().map(|s| sidecar_path(s)).unwrap_or_default();
    let named =
        |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: shard.settings: {e}", side.display());
    let req: R = serde_json::from_value(set.settings.clone()).map_err(|e| named(&e))?;
    let study = check(req).map_err(|e| named(&e))?;
    if let Some((sc, _)) = set.rederived_scenario()? {
        set.check_rederived("scenario", &serde_json::to_value(&sc)?)?;
    }
    Ok(study)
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
pub fn merge_reachable(set: &ShardSet, shards: &[PathBuf], out: &Path) -> Result<()> {
    crate::output::require_ext(out, "csv", "--out")?;
    let study = request(set, shards, |r: YawReachableRequest| r.check())?;
    let sim = &study.sim;
    let starts = starts(set, sim, study.grid_m)?;
    let mut cells = Vec::with_capacity(starts.len());
    for (i, row) in set.rows.iter().enumerate() {
        let c = ReachCell::read_row(&row.text, starts[i])
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        set.check_row(i, &rows::line(&c))?;
        c.check(sim)
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        cells.push(c);
    }
    set.check_digests()?;
    println!("merged {} shards of `yaw reachable`", set.count);
    write_reachable(sim, &cells, out)
}

/// Merges the shards of `yaw montecarlo` into exactly the unsharded command's files.
pub fn merge_montecarlo(set: &ShardSet, shards: &[PathBuf], out: &Path) -> Result<()> {
    crate::output::require_ext(out, "csv", "--out")?;
    let study = request(set, shards, |r: YawMontecarloRequest| r.check())?;
    let (sim, opts) = (&study.sim, study.options);
    let starts = starts(set, sim, opts.grid_m)?;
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
    let files = figures::write_montecarlo(sim, &cells, opts.grid_m, opts.trials, out)?;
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
