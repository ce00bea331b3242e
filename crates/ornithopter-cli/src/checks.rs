//! Checks of command-line values before any work starts: finite, in range, and what
//! they imply (steps, rows, cells, threads) against `ornithopter::limits`. Every error
//! names the flag, the value and the limit.

use anyhow::{bail, Result};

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

/// `--threads`: the count given or the library's default (every core), by the library's
/// one thread rule (`ornithopter::request::threads`); above the machine's cores a warning.
pub fn thread_count(given: Option<usize>) -> Result<usize> {
    let n =
        ornithopter::request::threads("threads", given).map_err(|e| request_error(&e, &flag_of))?;
    if given.is_some() {
        warn_above_cores(n);
    }
    Ok(n)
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
