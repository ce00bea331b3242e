"""The numpy API: models, simulate, trim, linearize, Batch, and their error messages."""

import numpy as np
import pytest

import ornithopter as o


def test_bundled_model_loads_and_reports_its_body():
    m = o.load_model()
    assert m.reconstructed
    assert m.mass_kg == pytest.approx(0.0136)
    lo, hi = m.duty_range_pct
    assert 0 <= lo < hi <= 100


def test_simulate_columns_match_the_cli_csv_header():
    f = o.simulate(duty_pct=85.0, duration_s=2.0)
    assert list(f.keys()) == list(o.FLIGHT_COLUMNS)
    assert o.FLIGHT_COLUMNS[0] == "t_s" and o.FLIGHT_COLUMNS[-1] == "flight_path_deg"
    n = len(f["t_s"])
    assert n == 201  # every 10 ms from 0 to 2 s inclusive
    for c in o.FLIGHT_COLUMNS:
        assert f[c].dtype == np.float64 and f[c].shape == (n,)
    assert f["t_s"][-1] == pytest.approx(2.0)
    assert f["pitch_deg" if "pitch_deg" in f else "theta_deg"][0] == pytest.approx(40.0)
    assert f.meta["termination"] == "completed"
    assert f.meta["control_steps"] == 2000


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    df = o.simulate(duty_pct=80.0, duration_s=0.5).to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(o.FLIGHT_COLUMNS)


def test_callable_controller_flies_the_same_flight_as_constant_duty():
    calls = []

    def ctl(t_s, state):
        calls.append(t_s)
        assert len(state) == 6
        return 85.0

    a = o.simulate(duty_pct=85.0, duration_s=1.0)
    b = o.simulate(controller=ctl, duration_s=1.0)
    assert len(calls) == 1000 == b.meta["controller_calls"]
    for c in o.FLIGHT_COLUMNS:
        np.testing.assert_array_equal(a[c], b[c])


def test_callable_controller_exception_propagates():
    class Boom(Exception):
        pass

    def ctl(t_s, state):
        if t_s > 0.1:
            raise Boom("stop")
        return 85.0

    with pytest.raises(Boom, match="stop"):
        o.simulate(controller=ctl, duration_s=1.0)


def test_callable_controller_nan_is_a_simulation_error():
    with pytest.raises(o.SimulationError, match="NaN"):
        o.simulate(controller=lambda t, s: float("nan"), duration_s=0.1)


def test_pid_and_schedule_controllers():
    f = o.simulate(duty_pct=85.0, controller="pid", target_z_m=0.5, duration_s=10.0)
    assert abs(f["z_m"][-1] - 0.5) < 0.2
    g = o.simulate(controller="schedule", schedule=[(0, 70), (1, 90)], duration_s=2.0)
    assert g["duty_pct"][50] == 70 and g["duty_pct"][-1] == 90


def test_trim_is_the_reports_free_flight_point():
    t = o.trim(85.0)
    assert t["airspeed_mps"] == pytest.approx(1.3, abs=1e-6)
    assert t["passively_stable"]
    assert {"aoa_deg", "pitch_deg", "modes"} <= set(t)


def test_linearize_returns_arrays():
    lin = o.linearize(85.0)
    assert lin["A"].shape == (6, 6) and lin["B"].shape == (6, 1)
    assert lin["states"] == ("x_m", "z_m", "u_mps", "w_mps", "theta_rad", "q_radps")
    # Position does not feed back into the dynamics.
    np.testing.assert_array_equal(lin["A"][:, 0], np.zeros(6))
    # The trim is passively stable: the (u, w, theta, q) block's eigenvalues are in the left half-plane.
    ev = np.linalg.eigvals(lin["A"][2:, 2:])
    assert np.all(ev.real < 0)


# ---- errors: the CLI's messages, with the Python argument's name ----


def test_missing_model_file_names_the_file():
    with pytest.raises(o.ModelError, match="cannot load the model: /nonexistent/model.toml"):
        o.load_model("/nonexistent/model.toml")


def test_bad_table_names_file_and_line(tmp_path):
    m = o.load_model()
    src = m.path
    assert src.startswith("bundled:")
    (tmp_path / "t.csv").write_text("duty_pct,aoa_deg,airspeed_mps,thrust_n,lift_n,moment_nmm\n50,0,1,x,0,0\n")
    with pytest.raises(o.ModelError, match=r"t\.csv, line 2"):
        o.load_model(str(tmp_path / "t.csv"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"duty_pct": 150.0}, "duty_pct: 150 is outside the model's duty grid"),
        ({"duty_pct": float("nan")}, "duty_pct: NaN is outside"),
        ({"duty_pct": 85.0, "duration_s": -1.0}, "duration_s: must be a positive"),
        ({"duty_pct": 85.0, "x_m": float("inf")}, "x_m: must be a finite number"),
        ({}, "duty_pct: is required with controller='constant'"),
        ({"duty_pct": 85.0, "schedule": [(0, 80)]}, "schedule: is not used without controller='schedule'"),
        ({"duty_pct": 85.0, "controller": "lqr"}, "controller: expected 'constant'"),
        ({"duty_pct": 85.0, "integrator": "euler"}, "integrator: expected 'rk4' or 'dopri'"),
        ({"duty_pct": 85.0, "ground_z_m": 1.0}, "ground_z_m: 1 is above the starting height"),
        ({"duty_pct": 85.0, "duration_s": 1e9}, "duration_s"),
    ],
)
def test_bad_simulate_arguments_raise_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        o.simulate(**kwargs)


def test_wrong_types_raise_type_errors():
    with pytest.raises(TypeError):
        o.simulate(duty_pct="85")
    with pytest.raises(TypeError, match="model: expected an ornithopter.Model"):
        o.simulate("bundled", duty_pct=85.0)


# ---- Batch ----


def _trim_states(n):
    t = o.trim(85.0)
    s = np.array([0.0, 0.0, t["u_mps"], t["w_mps"], np.deg2rad(t["pitch_deg"]), 0.0])
    return np.tile(s, (n, 1))


def test_batch_matches_simulate_at_constant_duty():
    m = o.load_model()
    b = o.Batch(m, 3, substeps=10)
    st = _trim_states(3)
    st[:, 1] = [0.0, 0.1, -0.1]
    st[1, 5] = 0.2
    b.set_states(np.arange(3), st)
    state = b.state  # allocated once, written in place
    for _ in range(100):  # 1 s
        b.step(np.full(3, 80.0))
    assert b.state is not state or np.shares_memory(b.state, state)
    for i in range(3):
        x, z, u, w, th, q = st[i]
        vx = u * np.cos(th) + w * np.sin(th)
        vz = u * np.sin(th) - w * np.cos(th)
        f = o.simulate(duty_pct=80.0, duration_s=1.0, x_m=x, z_m=z, vx_mps=vx, vz_mps=vz,
                       pitch_deg=np.rad2deg(th), q_dps=np.rad2deg(q))
        got = b.state[i]
        want = [f["x_m"][-1], f["z_m"][-1], f["u_mps"][-1], f["w_mps"][-1],
                np.deg2rad(f["theta_deg"][-1]), np.deg2rad(f["q_dps"][-1])]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert np.all(b.status == 0) and np.all(b.elapsed_steps == 100)


def test_batch_bad_inputs():
    b = o.Batch(o.load_model(), 4)
    with pytest.raises(ValueError, match=r"duty_pct: expected shape \(4,\), got \(3,\)"):
        b.step(np.full(3, 80.0))
    with pytest.raises(ValueError, match="duty_pct: element 2 is NaN"):
        b.step(np.array([80, 80, np.nan, 80.0]))
    with pytest.raises(ValueError, match="duty_pct: element 0 is 120"):
        b.step(np.array([120, 80, 80, 80.0]))
    with pytest.raises(TypeError):
        b.step(np.full(4, 80, dtype=np.int32))
    with pytest.raises(TypeError):
        b.step(np.full((4, 1), 80.0))
    with pytest.raises(ValueError, match=r"states: expected shape \(2, 6\)"):
        b.set_states(np.array([0, 1]), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="index: element 0 is 9"):
        b.set_states(np.array([9]), np.zeros((1, 6)))
    with pytest.raises(ValueError, match="states: row 0 has a non-finite"):
        b.set_states(np.array([0]), np.full((1, 6), np.inf))
    with pytest.raises(ValueError, match="num_envs"):
        o.Batch(o.load_model(), 0)
    with pytest.raises(ValueError, match="mass_kg"):
        b.set_bodies(np.array([0]), np.array([-1.0]), np.array([3e-5]), np.array([1.0]))


def test_batch_divergence_is_a_status_not_a_crash():
    b = o.Batch(o.load_model(), 2)
    st = _trim_states(2)
    st[1, 5] = 250.0  # above the 200 rad/s pitch-rate bound
    b.set_states(np.arange(2), st)
    b.step(np.full(2, 85.0))
    assert b.status[0] == 0 and not b.terminated[0]
    assert b.status[1] == 1 and b.terminated[1] and b.reward[1] == 0.0
    frozen = b.state[1].copy()
    b.step(np.full(2, 85.0))
    np.testing.assert_array_equal(b.state[1], frozen)
    b.set_states(np.array([1]), st[:1])
    assert b.status[1] == 0


def test_model_with_body():
    m = o.load_model().with_body(mass_kg=0.015)
    assert m.mass_kg == 0.015
    with pytest.raises(ValueError, match="body parameters"):
        o.load_model().with_body(mass_kg=-1.0)
