"""Sharded studies (ornithopter.distributed, docs/distributed.md): the merged shards equal
the single call exactly, locally, on a local two-worker Ray cluster and on a local
two-worker Dask cluster; malformed splits and mismatched shards are refused."""

import importlib.util

import numpy as np
import pytest

import ornithopter
from ornithopter import distributed

MAP = dict(grid_m=0.3, trials=3, seed=11)


def assert_same(merged, whole):
    assert list(merged) == list(whole)
    for k, v in whole.items():
        if isinstance(v, np.ndarray):
            assert merged[k].dtype == v.dtype, k
            assert np.array_equal(merged[k], v), k
        else:
            assert merged[k] == v, k


@pytest.fixture(scope="module")
def whole_map():
    return ornithopter.window_success_map(**MAP)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_local_shards_merge_to_the_whole_map(whole_map, n):
    assert_same(distributed.run_local("window_success_map", n, **MAP), whole_map)


def test_local_shards_merge_to_the_whole_reachable_set():
    whole = ornithopter.reachable_set(grid_m=0.25)
    assert_same(distributed.run_local("reachable_set", 3, grid_m=0.25), whole)


MAP3D = dict(grid_m=0.6, trials=2, seed=5)


def test_3d_map_shards_merge_to_the_whole_map_and_match_the_cli_columns():
    whole = distributed.window3d_success_map(**MAP3D)
    assert list(whole)[:6] == ["x_m", "y_m", "z_m", "trials", "successes", "probability"]
    assert "left_view" in whole and "diverged" in whole
    assert np.all(whole["trials"] == 2) and whole["x_m"].size > 3
    for n in (2, 3):
        assert_same(distributed.run_local("window3d_success_map", n, **MAP3D), whole)
    height = distributed.window3d_success_map(map="height", **MAP3D)
    assert_same(distributed.run_local("window3d_success_map", 2, map="height", **MAP3D), height)
    other = distributed.window3d_success_map(overrides=["window3d.launch_height_m=1.2"], **MAP3D)
    assert not np.array_equal(other["z_m"], whole["z_m"])
    with pytest.raises(ValueError, match="map: expected"):
        distributed.shard_tasks("window3d_success_map", 2, map="side", **MAP3D)


def test_a_scenario_travels_as_toml_and_changes_the_result(whole_map):
    sc = ornithopter.window_scenario(overrides=["camera.hfov_deg=50"])
    merged = distributed.run_local("window_success_map", 2, sc, **MAP)
    assert_same(merged, ornithopter.window_success_map(sc, **MAP))
    assert merged["x_m"].size != whole_map["x_m"].size


def test_shards_are_strided_and_carry_their_cell_index():
    part = distributed.run_shard("window_success_map", 1, 3, None, MAP)
    idx = part["cell_index"]
    assert idx.dtype == np.uint64 and idx[0] == 1 and np.all(np.diff(idx) == 3)


@pytest.mark.parametrize(
    "index, count, says",
    [
        (3, 2, "shard 3/2: the index must be below the number of shards"),
        (0, 0, "shard 0/0: the number of shards must be at least 1"),
        (0, 100001, "at most 100000 shards"),
        (0, 78, "the study has only 77 cells"),
    ],
)
def test_malformed_shards_are_refused_naming_the_arguments(index, count, says):
    with pytest.raises(ValueError, match="shard_") as e:
        ornithopter._ornithopter.window_success_map_shard(index, count, **MAP)
    assert says in str(e.value)


def test_bad_calls_are_refused_before_work():
    with pytest.raises(ValueError, match="n_shards: expected 1 to 77"):
        distributed.shard_tasks("window_success_map", 0, **MAP)
    with pytest.raises(ValueError, match="study: expected one of"):
        distributed.shard_tasks("sweep", 2)
    with pytest.raises(ValueError, match="trials: not an option of reachable_set"):
        distributed.shard_tasks("reachable_set", 2, trials=3)
    with pytest.raises(TypeError, match="n_shards: expected an integer"):
        distributed.shard_tasks("reachable_set", 2.0)
    with pytest.raises(TypeError, match="scenario: expected"):
        distributed.shard_tasks("reachable_set", 2, scenario=3)


def test_merge_refuses_missing_repeated_and_foreign_shards():
    a = [distributed.run_shard("window_success_map", i, 3, None, MAP) for i in range(3)]
    with pytest.raises(ValueError, match="is missing"):
        distributed.merge_shards(a[:2])
    with pytest.raises(ValueError, match="appears 2 times"):
        distributed.merge_shards([a[0], a[0], a[1], a[2]])
    other_split = distributed.run_shard("window_success_map", 1, 2, None, MAP)
    with pytest.raises(ValueError, match="exactly once"):
        distributed.merge_shards([a[0], other_split])
    reach = distributed.run_shard("reachable_set", 1, 3, None, {"grid_m": 0.3})
    with pytest.raises(ValueError, match="not shards of one study"):
        distributed.merge_shards([a[0], reach])
    with pytest.raises(ValueError, match="no shards"):
        distributed.merge_shards([])


needs_ray = pytest.mark.skipif(
    importlib.util.find_spec("ray") is None,
    reason="the [ray] extra is not installed (pip install ./crates/ornithopter-py[ray]): Ray tests skipped",
)
needs_dask = pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="the [dask] extra is not installed (pip install ./crates/ornithopter-py[dask]): Dask tests skipped",
)


@needs_ray
def test_ray_two_worker_cluster_equals_the_local_run(whole_map):
    import shutil
    import tempfile

    import ray

    # A local cluster of two worker processes, its session files in a short scratch
    # folder (Ray's socket paths must stay under 108 bytes) removed afterwards.
    tmp = tempfile.mkdtemp(prefix="orn-ray-")
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=tmp, log_to_driver=False)
    try:
        assert_same(distributed.run_ray("window_success_map", 3, **MAP), whole_map)
        whole = ornithopter.reachable_set(grid_m=0.25)
        assert_same(distributed.run_ray("reachable_set", 2, grid_m=0.25), whole)
        whole3 = distributed.window3d_success_map(**MAP3D)
        assert_same(distributed.run_ray("window3d_success_map", 2, **MAP3D), whole3)
    finally:
        ray.shutdown()
        shutil.rmtree(tmp, ignore_errors=True)


@needs_dask
def test_dask_two_worker_cluster_equals_the_local_run(whole_map):
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            assert_same(
                distributed.run_dask("window_success_map", 3, client=client, **MAP),
                whole_map,
            )
            assert_same(
                distributed.run_dask("window3d_success_map", 2, client=client, **MAP3D),
                distributed.window3d_success_map(**MAP3D),
            )
        # The same call pointed at the scheduler's address, as at a real cluster.
        assert_same(
            distributed.run_dask(
                "window_success_map", 2, address=cluster.scheduler_address, **MAP
            ),
            whole_map,
        )
