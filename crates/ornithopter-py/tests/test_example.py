"""A few hundred steps of the learning example (examples/cem_altitude_hold.py)."""

import importlib.util
import pathlib

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "cem_altitude_hold.py"


def _load():
    spec = importlib.util.spec_from_file_location("cem_altitude_hold", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cem_improves_on_the_untrained_policy():
    cem = _load()
    horizon = 200
    mean, history = cem.train(iterations=2, population=16, episodes=2, horizon=horizon, seed=0, log=lambda s: None)
    assert len(history) == 2 and mean.shape == (7,)
    untrained = np.zeros(7)
    untrained[0] = 75.0
    r0 = cem.evaluate(untrained[None], 8, horizon, seed=123)[0]
    r1 = cem.evaluate(mean[None], 8, horizon, seed=123)[0]
    assert np.isfinite(r0) and np.isfinite(r1)
    assert r1 > r0, (r0, r1)
