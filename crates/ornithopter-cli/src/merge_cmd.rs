//! `ornithopter merge-shards`: puts the shards of a study run with `--shard i/n` back
//! together into exactly the files the unsharded command writes (docs/distributed.md).

use std::path::PathBuf;

use anyhow::{bail, Result};

/// `merge-shards`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Output CSV: the unsharded command's `--out` (its figures and sidecar are written
    /// beside it, as that command writes them).
    #[arg(long)]
    pub out: PathBuf,
    /// The shard CSVs (each with its NAME.csv.json sidecar), all shards of one run, in
    /// any order.
    #[arg(required = true, value_name = "SHARD.csv")]
    pub shards: Vec<PathBuf>,
}

/// Runs `merge-shards`.
pub fn run(a: MergeArgs) -> Result<()> {
    let out = std::path::absolute(&a.out).unwrap_or_else(|_| a.out.clone());
    for s in &a.shards {
        let s_abs = std::path::absolute(s).unwrap_or_else(|_| s.clone());
        if s_abs == out || ornithopter::formats::io::sidecar_path(&s_abs) == out {
            bail!(
                "--out {} is one of the shard files being merged; choose another output",
                a.out.display()
            );
        }
    }
    let set = crate::shard::read(&a.shards)?;
    match set.study.as_str() {
        crate::yaw_cmd::MONTECARLO_STUDY => crate::yaw_cmd::merge_montecarlo(&set, &a.out),
        crate::yaw_cmd::REACHABLE_STUDY => crate::yaw_cmd::merge_reachable(&set, &a.out),
        crate::window3d_cmd::MONTECARLO_STUDY => {
            crate::window3d_cmd::merge_montecarlo(&set, &a.out)
        }
        other => bail!(
            "the shards are of `{other}`, which this version cannot merge (it merges `{}`, `{}`, `{}`)",
            crate::yaw_cmd::MONTECARLO_STUDY,
            crate::yaw_cmd::REACHABLE_STUDY,
            crate::window3d_cmd::MONTECARLO_STUDY
        ),
    }
}
