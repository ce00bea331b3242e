"""Studies that outgrow one machine: the window Monte Carlo maps (2-D and 3-D) and the
reachable set split into deterministic shards and run by Ray or Dask (docs/distributed.md).

Shard ``i`` of ``n`` owns the grid cells ``c`` with ``c % n == i`` (strided, so every shard
gets a sample of the whole grid and about the same work). Every shard draws all the
study's random trials from the one seed, in order, and flies only its own cells, so a cell
has the same trials in any split; each shard's rows carry their global ``cell_index`` and
:func:`merge_shards` sorts them back. The merged result equals the single-machine call
(``ornithopter.window_success_map``, ``ornithopter.reachable_set``, and for the 3-D map
:func:`window3d_success_map`) exactly, array for array, whatever the number of shards,
workers or threads.

The same call runs locally, on a local cluster, or on a real one::

    from ornithopter import distributed
    m = distributed.run_local("window_success_map", 8, trials=40)           # no cluster
    m = distributed.run_ray("window_success_map", 8, trials=40)             # RAY_ADDRESS or local Ray
    m = distributed.run_ray("window_success_map", 8, address="ray://head:10001")
    m = distributed.run_dask("window_success_map", 8, address="tcp://scheduler:8786")

Ray and Dask are optional extras: ``pip install ./crates/ornithopter-py[ray]`` or
``[dask]``. A cluster without Python runs the CLI instead: ``ornithopter yaw montecarlo
--shard $SLURM_ARRAY_TASK_ID/N`` and ``ornithopter merge-shards``.
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import _ornithopter as _core

__all__ = [
    "STUDIES",
    "merge_shards",
    "window3d_success_map",
    "run_dask",
    "run_local",
    "run_ray",
    "run_shard",
    "shard_tasks",
]

#: The studies that can be sharded, and the keyword options each takes.
STUDIES: Dict[str, Tuple[str, ...]] = {
    "window_success_map": ("grid_m", "trials", "seed"),
    "reachable_set": ("grid_m",),
    # The CLI's `window3d montecarlo --map MAP` (without its 2-D comparison): `overrides`
    # as `--set` (`window3d.key=value` for the 3-D parameters), `model` a model file path
    # that every worker can read (None: the bundled H2Bird).
    "window3d_success_map": ("map", "grid_m", "trials", "seed", "overrides", "model"),
}

#: One unit of work: ``(study, shard_index, shard_count, scenario_toml, options)``; plain
#: data, so it pickles to any worker.
Task = Tuple[str, int, int, Optional[str], Dict[str, Any]]


def _check_study(study: str, options: Mapping[str, Any]) -> None:
    if study not in STUDIES:
        raise ValueError(
            f"study: expected one of {', '.join(sorted(STUDIES))}, got {study!r}"
        )
    unknown = sorted(set(options) - set(STUDIES[study]))
    if unknown:
        raise ValueError(
            f"{', '.join(unknown)}: not an option of {study} (it takes {', '.join(STUDIES[study])})"
        )


def _scenario_text(scenario: Any) -> Optional[str]:
    if scenario is None:
        return None
    if isinstance(scenario, str):
        return scenario
    if isinstance(scenario, _core.WindowScenario):
        return scenario.to_toml()
    raise TypeError(
        "scenario: expected an ornithopter.WindowScenario, its TOML text, or None, got "
        f"{type(scenario).__name__}"
    )


def shard_tasks(study: str, n_shards: int, scenario: Any = None, **options: Any) -> List[Task]:
    """The ``n_shards`` tasks of ``study`` (see :data:`STUDIES`), checked: any engine that can
    call :func:`run_shard` on each can run them."""
    _check_study(study, options)
    if isinstance(n_shards, bool) or not isinstance(n_shards, (int, np.integer)):
        raise TypeError(f"n_shards: expected an integer, got {type(n_shards).__name__}")
    n = int(n_shards)
    text = _scenario_text(scenario)
    if study == "window3d_success_map":
        opts = dict(options)
        if "overrides" in opts:
            if isinstance(opts["overrides"], (str, bytes)):
                raise TypeError("overrides: expected a list of 'section.key=value' strings, got one string")
            opts["overrides"] = list(opts["overrides"])
        if opts.get("model") is not None:
            try:
                opts["model"] = os.fspath(opts["model"])
            except TypeError:
                raise TypeError(
                    f"model: expected a model file path (str or os.PathLike) every worker can read, got {type(opts['model']).__name__}"
                ) from None
        cells = _core.window3d_cells(
            text,
            **{k: v for k, v in opts.items() if k in ("overrides", "model", "map", "grid_m", "trials")},
        )
        if n < 1 or n > cells:
            raise ValueError(f"n_shards: expected 1 to {cells} (the study's cells), got {n}")
        return [(study, i, n, text, dict(opts)) for i in range(n)]
    sc = None if text is None else _core.window_scenario_from_toml(text)
    cells = _core.window_cells(sc, study=study, grid_m=options.get("grid_m"))
    if n < 1 or n > cells:
        raise ValueError(
            f"n_shards: expected 1 to {cells} (the study's cells), got {n}"
        )
    return [(study, i, n, text, dict(options)) for i in range(n)]


def run_shard(
    study: str,
    shard_index: int,
    shard_count: int,
    scenario_toml: Optional[str] = None,
    options: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Any]:
    """Runs one shard in this process (the worker's side): the study's columns for the
    shard's cells, plus ``cell_index``. Releases the GIL while flying."""
    options = dict(options or {})
    _check_study(study, options)
    if study == "window3d_success_map":
        return _core.window3d_success_map_shard(shard_index, shard_count, scenario_toml, **options)
    sc = None if scenario_toml is None else _core.window_scenario_from_toml(scenario_toml)
    if study == "window_success_map":
        return _core.window_success_map_shard(shard_index, shard_count, sc, **options)
    return _core.reachable_set_shard(shard_index, shard_count, sc, **options)


def _run_task(task: Task) -> Dict[str, Any]:
    return run_shard(*task)


def merge_shards(parts: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """Puts shards back together: rows sorted by ``cell_index``, which must be exactly
    ``0 .. N-1``, each once (a missing or repeated shard is an error). Returns the columns
    of the unsharded call, without ``cell_index``."""
    if isinstance(parts, (str, bytes, Mapping)) or not isinstance(parts, Sequence):
        raise TypeError(f"parts: expected a list of shards (the dicts run_shard returns), got {type(parts).__name__}")
    if len(parts) == 0:
        raise ValueError("parts: no shards given")
    for k, p in enumerate(parts):
        if not isinstance(p, Mapping):
            raise TypeError(f"parts[{k}]: expected a shard (a dict of columns), got {type(p).__name__}")
    keys = list(parts[0].keys())
    for k, p in enumerate(parts):
        if list(p.keys()) != keys:
            raise ValueError(
                f"parts[{k}]: columns {list(p.keys())} differ from parts[0]'s {keys}: not shards of one study"
            )
        if "cell_index" not in p:
            raise ValueError(f"parts[{k}]: no cell_index column: not a shard")
        ci = np.asarray(p["cell_index"])
        if ci.ndim != 1 or (ci.dtype.kind not in "iu" and ci.size):
            raise TypeError(
                f"parts[{k}]['cell_index']: expected a 1-D integer array, got dtype {ci.dtype} of shape {ci.shape}"
            )
        if ci.size and ci.min() < 0:
            raise ValueError(f"parts[{k}]['cell_index']: cell {int(ci.min())} is negative")
        for c in keys:
            if len(p[c]) != ci.size:
                raise ValueError(
                    f"parts[{k}][{c!r}]: {len(p[c])} rows, but cell_index has {ci.size}: not a shard's columns"
                )
    index = np.concatenate([np.asarray(p["cell_index"]).astype(np.uint64) for p in parts])
    order = np.argsort(index, kind="stable")
    expected = np.arange(index.size, dtype=np.uint64)
    if not np.array_equal(index[order], expected):
        seen = np.bincount(index.astype(np.int64), minlength=index.size)
        twice = np.flatnonzero(seen > 1)
        missing = np.flatnonzero(seen[: index.size] == 0)
        raise ValueError(
            "parts: the shards do not cover the cells exactly once"
            + (f"; cell {int(twice[0])} appears {int(seen[twice[0]])} times" if twice.size else "")
            + (f"; cell {int(missing[0])} is missing" if missing.size else "")
            + " (a shard given twice, one missing, or shards of different splits)"
        )
    out: Dict[str, Any] = {}
    for k in keys:
        if k == "cell_index":
            continue
        cols = [p[k] for p in parts]
        if isinstance(cols[0], np.ndarray):
            out[k] = np.concatenate(cols)[order]
        else:
            flat = [v for c in cols for v in c]
            out[k] = [flat[int(i)] for i in order]
    return out


def window3d_success_map(scenario: Any = None, **options: Any) -> Dict[str, Any]:
    """The 3-D window Monte Carlo map in one call (one shard of one), the reference the
    sharded runs equal; options as in :data:`STUDIES`."""
    return run_local("window3d_success_map", 1, scenario, **options)


def run_local(study: str, n_shards: int, scenario: Any = None, **options: Any) -> Dict[str, Any]:
    """All shards in this process, one after the other (a reference for the engines)."""
    return merge_shards([_run_task(t) for t in shard_tasks(study, n_shards, scenario, **options)])


def run_ray(
    study: str,
    n_shards: int,
    scenario: Any = None,
    *,
    address: Optional[str] = None,
    **options: Any,
) -> Dict[str, Any]:
    """The shards as Ray tasks, merged. Uses the Ray session already started
    (``ray.init(...)``); otherwise starts or joins one with ``ray.init(address=address)``,
    which with ``address=None`` joins ``$RAY_ADDRESS`` when set and else starts Ray on this
    machine. Needs the ``[ray]`` extra."""
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "ornithopter.distributed.run_ray needs Ray: pip install ./crates/ornithopter-py[ray]"
        ) from e
    tasks = shard_tasks(study, n_shards, scenario, **options)
    if not ray.is_initialized():
        ray.init(address=address)
    remote = ray.remote(_run_task)
    return merge_shards(ray.get([remote.remote(t) for t in tasks]))


def run_dask(
    study: str,
    n_shards: int,
    scenario: Any = None,
    *,
    client: Any = None,
    address: Optional[str] = None,
    **options: Any,
) -> Dict[str, Any]:
    """The shards on Dask, merged: on ``client`` (a ``distributed.Client``), or on a new
    client of the scheduler at ``address`` (``tcp://host:8786``), or else as a
    ``dask.bag`` on the default (or active) scheduler. Needs the ``[dask]`` extra. Dask's
    process workers re-import the calling script: guard it with
    ``if __name__ == "__main__":``."""
    tasks = shard_tasks(study, n_shards, scenario, **options)
    if client is None and address is not None:
        try:
            from distributed import Client
        except ImportError as e:  # pragma: no cover
            raise ImportError(
                "ornithopter.distributed.run_dask needs Dask: pip install ./crates/ornithopter-py[dask]"
            ) from e
        with Client(address) as c:
            return merge_shards(c.gather(c.map(_run_task, tasks, pure=False)))
    if client is not None:
        return merge_shards(client.gather(client.map(_run_task, tasks, pure=False)))
    try:
        import dask.bag as db
    except ImportError as e:  # pragma: no cover
        raise ImportError(
            "ornithopter.distributed.run_dask needs Dask: pip install ./crates/ornithopter-py[dask]"
        ) from e
    return merge_shards(db.from_sequence(tasks, npartitions=len(tasks)).map(_run_task).compute())
