"""Times the sharded 2-D window map locally, on a two-process Dask LocalCluster and on two
local Ray workers, against the single call, and checks all four are equal (docs/distributed.md).
Needs the [ray,dask] extras: python crates/ornithopter-py/bench/distributed.py"""
import time, tempfile, shutil
import numpy as np
import ornithopter
from ornithopter import distributed

OPTS = dict(grid_m=0.05, trials=40, seed=2013)

def timed(label, f):
    t = time.perf_counter(); r = f(); dt = time.perf_counter() - t
    print(f"{label}: {dt:.2f} s"); return r

if __name__ == "__main__":
    whole = timed("window_success_map (one call, all cores)", lambda: ornithopter.window_success_map(**OPTS))
    print("cells", whole["x_m"].size, "flights", int(whole["trials"].sum()))
    loc = timed("run_local, 4 shards one after the other", lambda: distributed.run_local("window_success_map", 4, **OPTS))
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c, Client(c) as cl:
        dk = timed("run_dask, 4 shards on a 2-process LocalCluster", lambda: distributed.run_dask("window_success_map", 4, client=cl, **OPTS))
    import ray
    tmp = tempfile.mkdtemp(prefix="orn-ray-")
    t = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=tmp, log_to_driver=False)
    print(f"ray.init: {time.perf_counter()-t:.2f} s")
    try:
        rr = timed("run_ray, 4 shards on 2 local workers", lambda: distributed.run_ray("window_success_map", 4, **OPTS))
    finally:
        ray.shutdown(); shutil.rmtree(tmp, ignore_errors=True)
    for name, r in [("local", loc), ("dask", dk), ("ray", rr)]:
        assert all(np.array_equal(r[k], whole[k]) for k in whole), name
    print("all equal to the single call")
