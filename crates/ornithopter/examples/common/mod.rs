//! What the instruction-count examples (`batch_probe`, `batch3d_callgrind`) share: their
//! strict reading of arguments. Not an example itself (Cargo builds `examples/*.rs` and
//! `examples/*/main.rs`).

/// Argument `k` as a whole number in `lo..=hi`, or `default` when it is not given.
pub fn whole(
    args: &[String],
    k: usize,
    name: &str,
    default: u64,
    lo: u64,
    hi: u64,
) -> Result<u64, String> {
    match args.get(k) {
        None => Ok(default),
        Some(a) => match a.parse::<u64>() {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(format!(
                "{name} must be a whole number from {lo} to {hi}, got {a:?}"
            )),
        },
    }
}
