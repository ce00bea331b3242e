"""Speed of the Python package (figures in docs/performance.md and docs/python.md).

    python crates/ornithopter-py/bench/bench_vector_env.py [--envs 1024] [--steps 200]
        [--cli target/release/ornithopter]

1. The native vector environment (AltitudeHold-v0) at --envs sub-environments, 100 Hz
   control (10 RK4 steps at 1 kHz per environment step): environment steps per second on
   one core, through ``VectorEnv.step`` (numpy checks, copies, autoreset) and through the
   bare ``Batch.step``.
2. ``simulate`` of a 15 s flight from Python against the same flight timed inside Rust
   (``_rust_simulate_time_s``, no Python on the way) and, with --cli, the CLI's wall time
   (process start, model load and CSV writing included).
3. A Python callable as controller: its cost per call.

The peer's figure comes from bench_rotorpy_peer.py (RotorPy in its own venv). Medians of
repeated runs; the machine is shared, so read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time

import numpy as np

import ornithopter as o
from ornithopter.envs import AltitudeHoldVectorEnv


def median_time(f, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200, help="vector steps per timed run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cli", default=None, help="path of the ornithopter binary, to time `ornithopter simulate` too")
    a = ap.parse_args()
    os.environ.setdefault("RAYON_NUM_THREADS", "1")

    n = a.envs
    venv = AltitudeHoldVectorEnv(n, max_episode_steps=10_000)
    venv.reset(seed=0)
    acts = np.full((n, 1), 85.0, np.float32)

    def run_env():
        for _ in range(a.steps):
            venv.step(acts)

    t_env = median_time(run_env, a.repeats)
    b = venv._batch
    duty = np.full(n, 85.0)

    def run_batch():
        for _ in range(a.steps):
            b.step(duty)

    t_batch = median_time(run_batch, a.repeats)
    es = n * a.steps
    print(f"vector env, {n} envs, 100 Hz control (10 x 1 ms RK4 steps per env step), one core:")
    print(f"  VectorEnv.step: {es / t_env:12,.0f} env-steps/s  ({t_env / es * 1e6:.3f} us per env-step)")
    print(f"  Batch.step:     {es / t_batch:12,.0f} env-steps/s  ({t_batch / es * 1e6:.3f} us per env-step,"
          f" {t_batch / es / 10 * 1e9:.0f} ns per 1 ms physics step)")

    single = o.envs.AltitudeHoldEnv(max_episode_steps=10_000)
    single.reset(seed=0)
    a1 = np.array([85.0], np.float32)
    k = 20 * a.steps

    def run_single():
        for _ in range(k):
            single.step(a1)

    t_single = median_time(run_single, a.repeats)
    print(f"  single AltitudeHoldEnv.step: {t_single / k * 1e6:.1f} us a step ({k / t_single:,.0f} steps/s)")

    m = o.load_model()
    o.simulate(m, duty_pct=85.0)  # warm up
    reps = max(11, a.repeats * 4)
    # Interleaved, so that load from other processes hits both alike.
    py_t, rust_t, cb_t = [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        o.simulate(m, duty_pct=85.0, duration_s=15.0)
        py_t.append(time.perf_counter() - t0)
        rust_t.append(o._ornithopter._rust_simulate_time_s(m, 85.0, 15.0, 1))
        t0 = time.perf_counter()
        o.simulate(m, controller=lambda t, s: 85.0, duration_s=15.0)
        cb_t.append(time.perf_counter() - t0)
    t_py, t_rust, t_cb = (statistics.median(x) for x in (py_t, rust_t, cb_t))
    print(f"simulate, 15 s flight at 85 % duty (15,000 RK4 steps, 1,501 rows), medians of {reps} interleaved runs:")
    print(f"  from Python (dict of numpy columns): {t_py * 1e3:8.3f} ms")
    print(f"  inside Rust (same call, no Python):  {t_rust * 1e3:8.3f} ms")
    print(f"  Python overhead: {100 * (t_py / t_rust - 1):+.1f} %")
    if a.cli:
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "f.csv")
            cmd = [a.cli, "simulate", "--duty-pct", "85", "--out", out]
            subprocess.run(cmd, check=True, capture_output=True)
            t_cli = median_time(lambda: subprocess.run(cmd, check=True, capture_output=True), reps)
        print(f"  the CLI, wall time (process, model load, CSV): {t_cli * 1e3:8.3f} ms")

    calls = 15_000
    print("Python callable controller, called every 1 ms (15,000 calls):")
    print(f"  {t_cb * 1e3:8.3f} ms, {(t_cb - t_py) / calls * 1e6:.2f} us per call on top of the flight")

if __name__ == "__main__":
    main()
