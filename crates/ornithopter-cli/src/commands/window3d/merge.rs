//! `merge-shards` of the 3-D window studies: the shards of `window3d montecarlo` back
//! into the unsharded command's files, those of `window3d protocols` into its summary,
//! after checking every row against the recorded settings and its own arithmetic and
//! the settings against what they re-derive (docs/distributed.md).

use std::path::Path;

use anyhow::{Context, Result};

use super::*;
use ornithopter::studies::window::with_altitude_protocols::ProtocolTally;
use ornithopter::studies::window::with_altitude_protocols::Window3dProtocols;
use ornithopter::studies::window::with_altitude_protocols::Window3dProtocolsRequest;

/// Refuses shards whose recorded scenario or 3-D parameters are not the ones their
/// scenario file and overrides give (with the model, as the shards resolved them).
fn rederive(set: &ShardSet, source: &Window3dSource) -> Result<()> {
    if let Some((sc, w3)) = set.rederived_scenario()? {
        let r = Window3dSource {
            scenario: Some(sc),
            window3d: Some(parse_window3d_params(&w3)?),
            model_fingerprint: None,
            ..source.clone()
        };
        let (sim, _) = r.simulation().map_err(|e| refusal(e, "exact"))?;
        set.check_rederived("scenario", &serde_json::to_value(&sim.plane.scenario)?)?;
        set.check_rederived("window3d", &serde_json::to_value(&sim.params)?)?;
    }
    Ok(())
}

/// Merges the shards of `window3d montecarlo` into exactly the unsharded command's files:
/// the recorded settings are the request, which rebuilds the study the shards flew.
pub fn merge_montecarlo(set: &ShardSet, out: &Path) -> Result<()> {
    let req: Window3dMonteCarloRequest = serde_json::from_value(set.settings.clone())
        .context("the settings of the shards' sidecars are malformed")?;
    // The merge flies nothing, so the study is rebuilt on the arithmetic every processor
    // runs: shards flown on a fast path merge on a machine without it.
    let exact = Window3dMonteCarloRequest {
        math: ornithopter::sim::batch::BatchMath::Exact,
        ..req.clone()
    };
    let study = exact.check().map_err(|e| refusal(e, "exact"))?;
    rederive(set, &req.source)?;
    anyhow::ensure!(
        study.cells.len() == set.rows.len(),
        "the shards hold {} cells but their settings give {}",
        set.rows.len(),
        study.cells.len()
    );
    let mut r3 = Vec::with_capacity(study.cells.len());
    let mut p2 = Vec::new();
    for (i, row) in set.rows.iter().enumerate() {
        let fields = set.named_fields(i)?;
        let (c, s2, rebuilt) = study
            .read_shard_row(i, &fields)
            .map_err(|m| anyhow::anyhow!("{}: {m}", row.origin))?;
        set.check_row(i, &rebuilt)?;
        p2.push(p2_of(s2, study.trials));
        r3.push(c);
    }
    set.check_digests()?;
    println!("merged {} shards of `window3d montecarlo`", set.count);
    let name = file_name(out)?;
    let p2 = study.with_2d().then_some(p2);
    write_montecarlo(&study, out, &r3, p2, None, &name)
}

/// Merges the shards of `window3d protocols`: prints the unsharded command's summary.
pub fn merge_protocols(set: &ShardSet) -> Result<()> {
    let req: Window3dProtocolsRequest = serde_json::from_value(set.settings.clone())
        .context("the settings of the shards' sidecars are malformed")?;
    // As for the map: the merge flies nothing.
    let exact = Window3dProtocolsRequest {
        math: ornithopter::sim::batch::BatchMath::Exact,
        ..req.clone()
    };
    let study = exact.check().map_err(|e| refusal(e, "exact"))?;
    rederive(set, &req.source)?;
    // The settings the shards flew, re-derived where they can be: the model (by its
    // fingerprint), the scenario (from its file and overrides) and the edge protocol's
    // launches (from the scenario).
    let (edge, edge_starts) = (req.edge_launches.unwrap_or_default(), study.edge.len());
    anyhow::ensure!(
        edge == edge_starts as u64,
        "the shards' settings.edge_launches {edge} is not the {edge_starts} launches their scenario gives: the sidecars were edited"
    );
    let format = match set.setting_as::<String>("format")?.as_str() {
        "json" => crate::args::Format::Json,
        _ => crate::args::Format::Text,
    };
    anyhow::ensure!(
        set.rows.len() as u64 == study.units(),
        "the shards hold {} launches but their settings give {}",
        set.rows.len(),
        study.units()
    );
    let mut tally = ProtocolTally::default();
    for b in study.batches() {
        for g in b.first..b.first + b.len {
            let row = &set.rows[g as usize];
            let fields = set.named_fields(g as usize)?;
            let Some((o3, ok2, rebuilt)) = Window3dProtocols::read_row(&b, &fields) else {
                anyhow::bail!("{}: unknown outcome in `{}`", row.origin, row.text);
            };
            set.check_row(g as usize, &rebuilt)?;
            tally.add(b.protocol, o3, ok2);
        }
    }
    set.check_digests()?;
    eprintln!("merged {} shards of `window3d protocols`", set.count);
    print_protocols(format, &tally)
}
