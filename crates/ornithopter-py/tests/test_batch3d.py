"""ornithopter.Batch3d: the 3-D batch engine from numpy, against simulate3d; resets,
freezing, batch-size independence and the refusals of bad input."""

import numpy as np
import pytest

import ornithopter as o

DUTIES = np.array([70.0, 80.0, 85.0, 95.0, 100.0])
HEADINGS_DEG = np.array([0.0, 20.0, -35.0, 60.0, 10.0])
ELEVATORS_DEG = np.array([0.0, 2.0, -3.0, 0.0, 5.0])


def _final_of_simulate3d(duty, heading_deg, elevator_deg, duration_s):
    f = o.simulate3d(duty_pct=duty, heading_command_deg=heading_deg,
                     elevator_deg=elevator_deg, duration_s=duration_s)
    return f


def _batch(math="auto", n=len(DUTIES)):
    return o.Batch3d(o.load_model(), n, duty_pct=DUTIES[:n],
                     heading_command_rad=np.deg2rad(HEADINGS_DEG[:n]),
                     elevator_rad=np.deg2rad(ELEVATORS_DEG[:n]), math=math)


@pytest.mark.parametrize("math", ["exact", "auto"])
def test_batch3d_matches_simulate3d_at_held_inputs(math):
    b = _batch(math)
    assert b.num_vehicles == 5 and b.step_s == 0.001
    assert list(o.STATE3D_COLUMNS) == ["x_m", "y_m", "z_m", "qw", "qx", "qy", "qz", "u_mps",
                                       "v_mps", "w_mps", "p_radps", "q_radps", "r_radps"]
    b.step(1000)
    b.step(1000)  # two calls: the same as one of 2,000 steps
    assert b.t_s == pytest.approx(2.0)
    s = b.state
    assert s.shape == (5, 13) and s.dtype == np.float64
    assert np.all(b.status == 0) and np.all(np.isnan(b.event_t_s))
    for i in range(5):
        f = _final_of_simulate3d(DUTIES[i], HEADINGS_DEG[i], ELEVATORS_DEG[i], 2.0)
        cols = dict(zip(o.STATE3D_COLUMNS, s[i]))
        for c in ["x_m", "y_m", "z_m", "u_mps", "v_mps", "w_mps"]:
            # simulate3d's columns are the state, printed with 17 significant digits.
            tol = 0.0 if math == "exact" else 1e-9
            np.testing.assert_allclose(cols[c], f[c][-1], rtol=1e-12 + tol, atol=1e-12 + tol,
                                       err_msg=f"{math} vehicle {i} {c}")
        for c, d in [("p_radps", "p_dps"), ("q_radps", "q_dps"), ("r_radps", "r_dps")]:
            np.testing.assert_allclose(np.rad2deg(cols[c]), f[d][-1], rtol=1e-9, atol=1e-9)
    fast = ("avx512", "avx2_fma", "baseline")
    assert b.path == "exact" if math == "exact" else b.path in fast


def test_batch3d_results_do_not_depend_on_the_other_vehicles():
    b = _batch("auto")
    b.step(500)
    for i in range(5):
        alone = o.Batch3d(o.load_model(), 1, duty_pct=DUTIES[i],
                          heading_command_rad=np.deg2rad(HEADINGS_DEG[i]),
                          elevator_rad=np.deg2rad(ELEVATORS_DEG[i]))
        alone.step(500)
        assert np.array_equal(alone.state[0], b.state[i])
        two = o.Batch3d(o.load_model(), 2, duty_pct=DUTIES[i],
                        heading_command_rad=np.deg2rad(HEADINGS_DEG[i]),
                        elevator_rad=np.deg2rad(ELEVATORS_DEG[i]), threads=2)
        two.step(500)
        assert np.array_equal(two.state[1], b.state[i])


def test_batch3d_reset_starts_a_vehicle_over_and_inputs_change_in_flight():
    b = _batch("auto")
    start = b.state.copy()
    b.step(300)
    b.set_states(np.arange(5, dtype=np.int64), start)
    assert np.array_equal(b.state, start)
    b.step(300)
    fresh = _batch("auto")
    fresh.step(300)
    assert np.array_equal(b.state, fresh.state)
    # A new heading command for everyone, the elevator and duty kept where left out.
    b.set_inputs(DUTIES, heading_command_rad=0.5)
    b.step(1000)
    assert np.all(b.status == 0)
    head = np.arctan2(2 * (b.state[:, 3] * b.state[:, 6] + b.state[:, 4] * b.state[:, 5]),
                      1 - 2 * (b.state[:, 5] ** 2 + b.state[:, 6] ** 2))
    assert np.all(np.abs(head) < 1.5)


def test_batch3d_a_diverging_vehicle_freezes_and_reports_when():
    b = _batch("auto")
    st = b.state.copy()
    st[2, 10] = 250.0  # a roll rate above the 200 rad/s bound: frozen after one step
    b.set_states(np.array([2], dtype=np.int64), st[2:3])
    b.step(500)
    assert b.status[2] in (1, 3)
    assert b.event_t_s[2] == pytest.approx(0.001)
    frozen = b.state[2].copy()
    b.step(10)
    assert np.array_equal(b.state[2], frozen)
    assert np.all(b.status[[0, 1, 3, 4]] == 0)


def test_batch3d_bad_inputs_are_refused_and_change_nothing():
    m = o.load_model()
    with pytest.raises(ValueError, match="num_vehicles: must be 1 to"):
        o.Batch3d(m, 0, duty_pct=80.0)
    with pytest.raises(ValueError, match="step_s"):
        o.Batch3d(m, 2, duty_pct=80.0, step_s=float("nan"))
    with pytest.raises(ValueError, match="math: must be one of"):
        o.Batch3d(m, 2, duty_pct=80.0, math="avx9")
    with pytest.raises(ValueError, match="threads: must be at least 1, got 0"):
        o.Batch3d(m, 2, duty_pct=80.0, threads=0)
    with pytest.raises(ValueError, match=r"threads: 10000 is above the limit of 256 threads"):
        o.Batch3d(m, 2, duty_pct=80.0, threads=10_000)
    with pytest.raises(ValueError, match=r"duty_pct: expected a 1-D array of shape \(2,\), got shape \(3,\)"):
        o.Batch3d(m, 2, duty_pct=np.array([80.0, 80.0, 80.0]))
    with pytest.raises(ValueError, match="vehicle 1: duty_pct must be between 0 and 100"):
        o.Batch3d(m, 2, duty_pct=np.array([80.0, 120.0]))
    b = o.Batch3d(m, 3, duty_pct=80.0)
    before = b.state.copy()
    with pytest.raises(ValueError, match="vehicle 2: heading_command_rad must be finite"):
        b.set_inputs(80.0, heading_command_rad=np.array([0.0, 0.0, np.nan]))
    with pytest.raises(ValueError, match="elevator_rad must be within"):
        b.set_inputs(80.0, elevator_rad=2.0)
    with pytest.raises(ValueError, match=r"states: expected a 2-D array of shape \(1, 13\)"):
        b.set_states(np.array([0], dtype=np.int64), np.zeros((1, 12)))
    bad = before[:2].copy()
    bad[1, 3] = 2.0  # not a unit quaternion
    with pytest.raises(ValueError, match="row 1: vehicle 1: the reset attitude must be a unit"):
        b.set_states(np.array([0, 1], dtype=np.int64), bad)
    with pytest.raises(ValueError, match="index: element 0 is 7"):
        b.set_states(np.array([7], dtype=np.int64), before[:1])
    with pytest.raises(ValueError, match="steps: must be at least 1"):
        b.step(0)
    # Nothing above changed the batch: it flies as a fresh one.
    b.step(100)
    fresh = o.Batch3d(m, 3, duty_pct=80.0)
    fresh.step(100)
    assert np.array_equal(b.state, fresh.state)
