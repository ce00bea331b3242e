//! `ornithopter merge-shards`: puts the shards of a study run with `--shard i/n` back
//! together into exactly the files the unsharded command writes (docs/distributed.md).

use std::path::PathBuf;

use anyhow::{bail, Result};

/// `merge-shards`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Output CSV: the unsharded command's `--out` (its figures and sidecar are written
    /// beside it, as that command writes them). Not for `window3d protocols`, whose
    /// merge prints the summary the unsharded command prints.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The shard CSVs (each with its NAME.csv.json sidecar), all shards of one run, in
    /// any order.
    #[arg(required = true, value_name = "SHARD.csv")]
    pub shards: Vec<PathBuf>,
}

/// Runs `merge-shards`.
pub fn run(a: MergeArgs) -> Result<()> {
    let set = crate::shard::read(&a.shards)?;
    if set.study == crate::commands::window3d::PROTOCOLS_STUDY {
        if a.out.is_some() {
            bail!("--out does nothing when merging `window3d protocols` (the unsharded command writes no file; the merge prints its summary); remove it");
        }
        return crate::commands::window3d::merge_protocols(&set);
    }
    let Some(out_arg) = a.out else {
        bail!(
            "--out is needed: the CSV the unsharded `{}` would write",
            set.study
        );
    };
    let out = std::path::absolute(&out_arg).unwrap_or_else(|_| out_arg.clone());
    for s in &a.shards {
        let s_abs = std::path::absolute(s).unwrap_or_else(|_| s.clone());
        if s_abs == out || ornithopter::formats::io::sidecar_path(&s_abs) == out {
            bail!(
                "--out {} is one of the shard files being merged; choose another output",
                out_arg.display()
            );
        }
    }
    match set.study.as_str() {
        crate::commands::yaw::MONTECARLO_STUDY => crate::commands::yaw::merge_montecarlo(&set, &a.shards, &out_arg),
        crate::commands::yaw::REACHABLE_STUDY => crate::commands::yaw::merge_reachable(&set, &a.shards, &out_arg),
        crate::commands::window3d::MONTECARLO_STUDY => {
            crate::commands::window3d::merge_montecarlo(&set, &out_arg)
        }
        other => bail!(
            "the shards are of `{other}`, which this version cannot merge (it merges `{}`, `{}`, `{}`, `{}`)",
            crate::commands::yaw::MONTECARLO_STUDY,
            crate::commands::yaw::REACHABLE_STUDY,
            crate::commands::window3d::MONTECARLO_STUDY,
            crate::commands::window3d::PROTOCOLS_STUDY
        ),
    }
}
