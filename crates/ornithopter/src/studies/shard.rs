//! Deterministic shards of a study, so one that outgrows a machine runs as `count`
//! independent jobs (a batch-scheduler array, Ray or Dask tasks) whose merged result
//! is the single-machine result byte for byte.
//!
//! A study has `n` units of work numbered `0..n` (a Monte Carlo sample, or a grid
//! cell with all its trials). Shard `index` of `count` owns the units whose number is
//! `index` modulo `count` (strided, not contiguous blocks): neighbouring cells of a
//! grid cost about the same, so striding gives every shard a sample of the whole grid
//! and about the same running time, where contiguous blocks would hand one shard all
//! the long flights far from the window. Every shard still draws all `n` samples from
//! the one seeded generator in index order (drawing is cheap next to flying), so a
//! unit gets the same random numbers whichever shard runs it; results carry their
//! global unit number, so merging is a sort by that number.
//!
//! See docs/distributed.md.

use crate::limits::MAX_SHARDS;

/// Shard `index` of `count` (`0 <= index < count`, `1 <= count <= MAX_SHARDS`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Shard {
    index: u64,
    count: u64,
}

/// Why a shard specification was refused; the message names the value and the limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not of the form `i/n` with two non-negative integers.
    #[error("shard `{0}`: expected i/n with integers 0 <= i < n, for example 0/4")]
    Syntax(String),
    /// `count` is zero.
    #[error("shard {index}/0: the number of shards must be at least 1")]
    NoShards {
        /// The index given.
        index: u64,
    },
    /// `count` is above [`MAX_SHARDS`].
    #[error("shard {index}/{count}: at most {max} shards (docs/limits.md)", max = MAX_SHARDS)]
    TooMany {
        /// The index given.
        index: u64,
        /// The count given.
        count: u64,
    },
    /// `index >= count`.
    #[error("shard {index}/{count}: the index must be below the number of shards (shards are numbered 0 to {last})", last = count - 1)]
    IndexOutOfRange {
        /// The index given.
        index: u64,
        /// The count given.
        count: u64,
    },
    /// More shards than units of work: some shard would have nothing to do.
    #[error("shard {index}/{count}: the study has only {units} {what}, so at most {units} shards")]
    MoreShardsThanUnits {
        /// The index given.
        index: u64,
        /// The count given.
        count: u64,
        /// Units of work in the study.
        units: u64,
        /// What a unit is (`cells`, `launches`), for the message.
        what: &'static str,
    },
}

impl Shard {
    /// The whole study as one shard (`0/1`).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`, checked.
    pub fn new(index: u64, count: u64) -> Result<Shard, ShardError> {
        if count == 0 {
            return Err(ShardError::NoShards { index });
        }
        if count > MAX_SHARDS {
            return Err(ShardError::TooMany { index, count });
        }
        if index >= count {
            return Err(ShardError::IndexOutOfRange { index, count });
        }
        Ok(Shard { index, count })
    }

    /// Parses `i/n` (as `--shard 2/8` and `$SLURM_ARRAY_TASK_ID/N` give it).
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let syntax = || ShardError::Syntax(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(syntax)?;
        let num = |t: &str| {
            if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
                return Err(syntax());
            }
            t.parse::<u64>().map_err(|_| syntax())
        };
        Shard::new(num(i)?, num(n)?)
    }

    /// This shard's index, `0..count`.
    pub fn index(&self) -> u64 {
        self.index
    }

    /// The number of shards.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Whether unit `i` belongs to this shard.
    pub fn owns(&self, i: u64) -> bool {
        i % self.count == self.index
    }

    /// The units of `0..n` this shard owns, in increasing order.
    pub fn units(&self, n: u64) -> impl Iterator<Item = u64> {
        (self.index..n).step_by(self.count as usize)
    }

    /// How many units of `0..n` this shard owns.
    pub fn len(&self, n: u64) -> u64 {
        if n <= self.index {
            0
        } else {
            (n - self.index).div_ceil(self.count)
        }
    }

    /// Whether this shard owns no unit of `0..n`.
    pub fn is_empty(&self, n: u64) -> bool {
        self.len(n) == 0
    }

    /// Refuses a split into more shards than the study has units (`what`: `cells`,
    /// `launches`), where some shard would have nothing to do.
    pub fn check_units(&self, units: u64, what: &'static str) -> Result<(), ShardError> {
        if self.count > units {
            return Err(ShardError::MoreShardsThanUnits {
                index: self.index,
                count: self.count,
                units,
                what,
            });
        }
        Ok(())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        Shard::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_shards_partition_the_units_exactly_once() {
        for n in [0u64, 1, 2, 7, 100] {
            for count in 1..=5u64 {
                let mut seen = vec![0u32; n as usize];
                for index in 0..count {
                    let s = Shard::new(index, count).unwrap();
                    let units: Vec<u64> = s.units(n).collect();
                    assert_eq!(units.len() as u64, s.len(n), "{s} of {n}");
                    assert!(units.iter().all(|&i| s.owns(i)));
                    for i in units {
                        seen[i as usize] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "n {n} count {count}");
            }
        }
    }

    #[test]
    fn val_parse_accepts_i_of_n_and_refuses_the_rest() {
        assert_eq!(Shard::parse("0/1").unwrap(), Shard::WHOLE);
        assert_eq!(Shard::parse("2/3").unwrap().to_string(), "2/3");
        for bad in [
            "",
            "/",
            "1",
            "a/b",
            "1/b",
            "-1/2",
            "1/-2",
            "+1/2",
            " 1/2",
            "1/2 ",
            "1/2/3",
            "1.0/2",
            "1/99999999999999999999999",
        ] {
            assert!(
                matches!(Shard::parse(bad), Err(ShardError::Syntax(_))),
                "{bad:?}"
            );
        }
        assert_eq!(
            Shard::parse("3/2").unwrap_err(),
            ShardError::IndexOutOfRange { index: 3, count: 2 }
        );
        assert_eq!(
            Shard::parse("2/2").unwrap_err().to_string(),
            "shard 2/2: the index must be below the number of shards (shards are numbered 0 to 1)"
        );
        assert_eq!(
            Shard::parse("0/0").unwrap_err(),
            ShardError::NoShards { index: 0 }
        );
        assert!(matches!(
            Shard::new(0, MAX_SHARDS + 1),
            Err(ShardError::TooMany { .. })
        ));
        assert!(Shard::new(MAX_SHARDS - 1, MAX_SHARDS).is_ok());
        let s = Shard::new(1, 4).unwrap();
        assert!(s.check_units(4, "cells").is_ok());
        assert_eq!(
            s.check_units(3, "cells").unwrap_err().to_string(),
            "shard 1/4: the study has only 3 cells, so at most 3 shards"
        );
    }
}
