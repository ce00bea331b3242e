//! Shard files on the command line: `--shard i/n` and the staged writing and checked
//! reading of a shard's CSV and sidecar (`ornithopter::studies::shard_file`,
//! docs/distributed.md).

use std::path::{Path, PathBuf};

use anyhow::Result;
use ornithopter::formats::io::sidecar_path;
use ornithopter::studies::shard::Shard;
pub use ornithopter::studies::shard_file::{ShardFile, ShardSet};

/// `--shard I/N`, shared by the studies that can be split.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ShardArg {
    /// Run only shard I of N (0 <= I < N; units I, I+N, I+2N, ...) and write its rows,
    /// each with its global index, and the sidecar NAME.csv.json that `ornithopter
    /// merge-shards` checks; the merged shards equal the unsharded output byte for byte
    /// (docs/distributed.md). No figure is drawn for a shard. [default: the whole study]
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
}

impl ShardArg {
    /// The shard asked for, checked (`crate::checks::shard`).
    pub fn get(&self) -> Result<Option<Shard>> {
        self.shard.as_deref().map(crate::checks::shard).transpose()
    }
}

/// Stages the shard's CSV at `out` and its sidecar `out.json`; returns both paths.
pub fn write(out: &Path, f: &ShardFile) -> Result<Vec<PathBuf>> {
    crate::output::require_ext(out, "csv", "--out")?;
    let (csv, side) = f.render()?;
    crate::output::write(out, csv.as_bytes())?;
    let side_path = sidecar_path(out);
    crate::output::write(&side_path, side.as_bytes())?;
    Ok(vec![out.to_path_buf(), side_path])
}

/// Reads and checks the shards `paths` of one study (`shard_file::read`); every path
/// must end in `.csv`.
pub fn read(paths: &[PathBuf]) -> Result<ShardSet> {
    let csv = |p: &Path| {
        crate::output::require_ext(p, "csv", "a shard file").map_err(|e| format!("{e:#}"))
    };
    Ok(ornithopter::studies::shard_file::read(paths, &csv)?)
}
