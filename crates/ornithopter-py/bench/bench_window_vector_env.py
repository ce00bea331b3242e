"""Speed of the window task's vector environments (figures in docs/python.md).

    python crates/ornithopter-py/bench/bench_window_vector_env.py [--envs 1024] [--threads 2]

Environment steps per second through ``VectorEnv.step`` (numpy checks, copies, autoreset)
of ``ornithopter/Window-v0`` and ``ornithopter/Window3d-v0`` made with ``gymnasium.make_vec``
(the native ``WindowVectorEnv``), and of one ``WindowEnv`` stepped alone, with a constant
action (heading command 0, 85 % duty in 3-D), so episodes end and autoreset as they do
under a policy. One environment step is one guidance period (0.1 s: 30 inner steps of the
camera loop at 300 Hz, each one RK4 step of the 3-D body in 3-D). Medians of repeated
runs; the machine is shared, so read them as orders of magnitude.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--threads", type=int, default=2, help="rayon threads (RAYON_NUM_THREADS)")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated guidance time per timed run, s")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    if "ornithopter" in sys.modules:
        raise SystemExit("run as a script: the thread count is fixed when the package loads")
    os.environ["RAYON_NUM_THREADS"] = str(a.threads)
    import gymnasium as gym
    import numpy as np

    import ornithopter  # noqa: F401  (registers the environments)
    from ornithopter.envs import WindowEnv

    for env_id, three_d in (("ornithopter/Window-v0", False), ("ornithopter/Window3d-v0", True)):
        n = a.envs
        v = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
        v.reset(seed=0)
        act = np.zeros((n, 2 if three_d else 1), np.float32)
        if three_d:
            act[:, 1] = 85.0
        steps = max(1, round(a.seconds / v.unwrapped.dt))

        def run():
            for _ in range(steps):
                v.step(act)

        ts = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            run()
            ts.append(time.perf_counter() - t0)
        t = statistics.median(ts)
        e = WindowEnv(three_d)
        e.reset(seed=0)
        k = 200
        t0 = time.perf_counter()
        for _ in range(k):
            _, _, term, trunc, _ = e.step(act[0])
            if term or trunc:
                e.reset()
        t1 = (time.perf_counter() - t0) / k
        print(f"{env_id}: {n} envs, {a.threads} threads: {n * steps / t:12,.0f} env-steps/s"
              f" ({t / (n * steps) * 1e6:.2f} us an env-step); one WindowEnv: {1 / t1:10,.0f} steps/s")


if __name__ == "__main__":
    main()
