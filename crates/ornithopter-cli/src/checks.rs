//! Checks of command-line values before any work starts: finite, in range, and what
//! they imply (steps, rows, cells, threads) against `ornithopter::limits`. Every error
//! names the flag, the value and the limit.

use anyhow::{bail, Result};
use ornithopter::limits::MAX_THREADS;

/// The flag of a library request's field: `duration_s` is `--duration-s`.
pub fn flag_of(field: &str) -> String {
    format!("--{}", field.replace('_', "-"))
}

/// A library request's refusal with its fields spelt as flags by `flag`: `--duration-s
/// must be a positive number, got -5`.
pub fn request_error(
    e: &ornithopter::sim::request3d::RequestError,
    flag: &dyn Fn(&str) -> String,
) -> anyhow::Error {
    anyhow::anyhow!("{} {}", flag(&e.field), e.render_message(flag))
}

/// Worker threads for `--threads n`: at least 1 and at most [`MAX_THREADS`]; above the
/// machine's available parallelism a warning on stderr (the results do not change).
pub fn threads(n: usize) -> Result<usize> {
    if n == 0 {
        bail!("--threads must be at least 1, got 0");
    }
    if n > MAX_THREADS {
        bail!("--threads {n} is above the limit of {MAX_THREADS} threads (docs/limits.md)");
    }
    warn_above_cores(n);
    Ok(n)
}

/// A warning on stderr when `n` worker threads (already checked) are more than the
/// machine's available parallelism: the results do not change, the run only slows.
pub fn warn_above_cores(n: usize) {
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if n > cores {
        eprintln!(
            "warning: --threads {n} is more than this machine's {cores} available cores; the extra threads only add overhead (results do not depend on the thread count)"
        );
    }
}

/// `--threads`: the count given (checked by [`threads`]) or the library's default,
/// every core (`ornithopter::limits::default_threads`).
pub fn thread_count(given: Option<usize>) -> Result<usize> {
    match given {
        Some(n) => threads(n),
        None => Ok(ornithopter::limits::default_threads()),
    }
}

/// Runs `work` on a pool of `n` worker threads (the studies' parallel loops use it).
pub fn on_threads<T: Send>(n: usize, work: impl FnOnce() -> T + Send) -> Result<T> {
    Ok(rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()?
        .install(work))
}

/// A flag given in a mode where it does nothing.
pub fn unused(flag: &str, given: bool, why: &str) -> Result<()> {
    if given {
        bail!("--{flag} does nothing {why}; remove it");
    }
    Ok(())
}

/// `--shard I/N`: two integers with `0 <= I < N <= MAX_SHARDS` (docs/distributed.md).
pub fn shard(v: &str) -> Result<ornithopter::studies::shard::Shard> {
    ornithopter::studies::shard::Shard::parse(v).map_err(|e| anyhow::anyhow!("--{e}"))
}
