//! A generic seeded, parallel Monte Carlo runner.
//!
//! Determinism does not depend on the thread count because randomness is only drawn
//! in one place: all samples are drawn first, in index order, from one
//! `rand_pcg::Pcg64` seeded with the caller's seed; the runs then execute in parallel
//! with rayon and the results are put back in index order. A run that needs its own
//! randomness (noise during a simulation) should draw a sub-seed in `draw` and seed its
//! own generator from it, as [`crate::studies::window::trials::success_map`] does.
//!
//! Sharding (the `keep` of [`run_monte_carlo`], [`crate::studies::shard`]) follows from the
//! same rule: a shard draws every sample in index order, runs only its own indices
//! (strided, `i % count == index`) and returns them with their global index, so the
//! shards' results sorted by index are the single run's, whatever machine ran them.
//!
//! Progress goes through a plain callback so the library does not depend on a
//! terminal crate: it receives the number of finished runs, is called from worker
//! threads, about 200 times per study, and once at the end with the total.

use std::sync::atomic::{AtomicU64, Ordering};

use rand::SeedableRng;
use rayon::prelude::*;

/// The Monte Carlo driver: draws all `n` samples with `draw(index, rng)` in index order
/// from one generator seeded with `seed`, runs `run(index, &sample)` in parallel on those
/// whose index `keep` accepts (`&|_| true` for the whole study, `&|i| shard.owns(i)` for
/// shard `shard`), and returns them with their index, in index order. The shards'
/// results, sorted by index, are the whole study's. Progress counts the kept runs.
pub fn run_monte_carlo<S, R, D, F>(
    n: u64,
    seed: u64,
    mut draw: D,
    run: F,
    keep: &(dyn Fn(u64) -> bool + Sync),
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<(u64, R)>
where
    S: Send + Sync,
    R: Send,
    D: FnMut(u64, &mut rand_pcg::Pcg64) -> S,
    F: Fn(u64, &S) -> R + Sync + Send,
{
    let samples = draw_samples(n, seed, &mut draw, keep);
    let total = samples.len() as u64;
    let done = AtomicU64::new(0);
    let every = (total / 200).max(1);
    let mut results: Vec<(u64, R)> = samples
        .par_iter()
        .with_min_len(16)
        .map(|(i, s)| {
            let r = run(*i, s);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(every) && d != total {
                progress(d);
            }
            (*i, r)
        })
        .collect();
    // `collect` on an indexed parallel iterator already keeps order; the sort makes the
    // guarantee explicit and costs nothing on sorted input.
    results.sort_by_key(|(i, _)| *i);
    progress(total);
    results
}

/// The draw of [`run_monte_carlo`] on its own: all `n` samples in index order
/// from one generator seeded with `seed`, the ones `keep` accepts returned with their
/// index (for runners that fly the samples in chunks, as the window studies do).
pub fn draw_samples<S>(
    n: u64,
    seed: u64,
    mut draw: impl FnMut(u64, &mut rand_pcg::Pcg64) -> S,
    keep: &(dyn Fn(u64) -> bool + Sync),
) -> Vec<(u64, S)> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    // Every sample is drawn, kept or not, so each index sees the same random numbers
    // in every shard; only the kept ones are held.
    (0..n)
        .filter_map(|i| {
            let s = draw(i, &mut rng);
            keep(i).then_some((i, s))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::shard::Shard;
    use rand::Rng;

    fn whole<S: Send + Sync, R: Send>(
        n: u64,
        seed: u64,
        draw: impl FnMut(u64, &mut rand_pcg::Pcg64) -> S,
        run: impl Fn(u64, &S) -> R + Sync + Send,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Vec<R> {
        run_monte_carlo(n, seed, draw, run, &|_| true, progress)
            .into_iter()
            .map(|(_, r)| r)
            .collect()
    }

    fn study() -> Vec<f64> {
        whole(
            1000,
            42,
            |_, rng| rng.random::<f64>(),
            |i, &x| x * x + i as f64,
            &|_| {},
        )
    }

    #[test]
    fn val_results_identical_on_one_and_two_threads() {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(study);
        let b = two.install(study);
        assert_eq!(a, b);
        assert_eq!(a.len(), 1000);
    }

    #[test]
    fn val_progress_reaches_total_and_results_are_in_index_order() {
        let last = AtomicU64::new(0);
        let r = whole(
            500,
            1,
            |i, _| i,
            |i, &s| {
                assert_eq!(i, s);
                s
            },
            &|d| {
                last.fetch_max(d, Ordering::Relaxed);
            },
        );
        assert_eq!(last.load(Ordering::Relaxed), 500);
        assert!(r.iter().enumerate().all(|(i, &v)| v == i as u64));
    }

    #[test]
    fn regress_different_seeds_give_different_samples() {
        let a = whole(10, 1, |_, rng| rng.random::<u64>(), |_, &s| s, &|_| {});
        let b = whole(10, 2, |_, rng| rng.random::<u64>(), |_, &s| s, &|_| {});
        assert_ne!(a, b);
    }

    #[test]
    fn val_merged_shards_equal_the_whole_study_on_one_and_two_threads() {
        let whole = study();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for count in 1..=3 {
                let mut merged: Vec<(u64, f64)> = (0..count)
                    .flat_map(|index| {
                        pool.install(|| {
                            let shard = Shard::new(index, count).unwrap();
                            run_monte_carlo(
                                1000,
                                42,
                                |_, rng| rng.random::<f64>(),
                                |i, &x| x * x + i as f64,
                                &|i| shard.owns(i),
                                &|_| {},
                            )
                        })
                    })
                    .collect();
                merged.sort_by_key(|(i, _)| *i);
                let idx: Vec<u64> = merged.iter().map(|(i, _)| *i).collect();
                assert_eq!(idx, (0..1000).collect::<Vec<_>>());
                let v: Vec<f64> = merged.into_iter().map(|(_, r)| r).collect();
                assert_eq!(v, whole, "{count} shards on {threads} threads");
            }
        }
    }
}
