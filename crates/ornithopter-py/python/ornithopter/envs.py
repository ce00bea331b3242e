"""Gymnasium environments over the Rust batch engine.

``ornithopter/AltitudeHold-v0`` (:class:`AltitudeHoldEnv`): the sagittal H2Bird starts near
its trim at ``trim_duty_pct`` with a seeded perturbation and must hold the altitude it
started from (``target_z_m``, 0 m) and the trim airspeed, with the wing-drive duty cycle as
its only control. One environment step is one control period of 0.01 s (10 RK4 steps at
1 kHz, the report's rate).

- observation (float32, shape (6,)): ``[dz_m, climb_rate_mps, airspeed_error_mps, aoa_rad,
  theta_rad, q_radps]``: height above the set-point (m), world vertical speed (m/s, up
  positive), airspeed minus its set-point (m/s), angle of attack (rad), pitch (rad,
  nose-up positive), pitch rate (rad/s).
- action (float32, shape (1,)): duty cycle, percent, inside the model's duty grid
  (``Model.duty_range_pct``, 0 to 100 % for the bundled model). Out-of-space or NaN actions
  raise ``ValueError`` (they are not clipped); complex, bool, object and string actions raise
  ``TypeError`` (they are not cast).
- reward: ``1 - (dz_m / max_dz_m)**2 - speed_weight * min(1, (airspeed_error_mps /
  speed_scale_mps)**2)`` per step (defaults 1 m, 0.25, 0.5 m/s): at most 1, positive while
  near the set-points; 0 on a step that diverged.
- terminated: ``|dz_m| > max_dz_m``, or the vehicle diverged (airspeed > 50 m/s, pitch
  rate > 200 rad/s), left a grid axis whose policy is ``error``, or became non-finite
  (``info["status"]`` says which: 1, 2, 3).
- truncated: after ``max_episode_steps`` steps (default 1000, 10 s).
- reset(seed=..., options=...): options may hold ``target_z_m`` (m) and
  ``target_airspeed_mps`` (m/s); any other key raises ``ValueError``. ``step`` before the
  first reset or after the episode ended raises :class:`ResetNeeded`.
- ``env.target_z_m`` and ``env.target_airspeed_mps``: the running episode's set-points,
  settable and checked on set.
- domain randomisation: ``domain_randomization={"mass_kg": 0.1, "iyy_kgm2": 0.2,
  "pitch_damping_per_s": 0.2}`` draws each named body parameter per episode uniformly
  within +-that fraction of the model's value (seeded by the reset's seed).

:class:`AltitudeHoldVectorEnv` is the native vector version (one Rust batch, not N
environments), autoreset mode ``SAME_STEP``; :class:`WindowVectorEnv` and
:class:`Window3dVectorEnv` are those of the window task (see :class:`WindowEnv`);
:class:`SB3VecEnv` adapts any of them to stable-baselines3's ``VecEnv``.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _ornithopter as _core

_DR_KEYS = ("mass_kg", "iyy_kgm2", "pitch_damping_per_s")
_RESET_OPTIONS = ("target_z_m", "target_airspeed_mps")
_INIT_NOISE_KEYS = ("dz_m", "airspeed_mps", "pitch_deg", "q_dps")
_DEFAULT_INIT_NOISE = {"dz_m": 0.3, "airspeed_mps": 0.2, "pitch_deg": 5.0, "q_dps": 10.0}
# The library's bounds (limits::MAX_POSITION_M; SimConfig's divergence bounds), which
# `Batch` applies to the set-points and states it is given.
_MAX_POSITION_M = _core.MAX_POSITION_M
_MAX_AIRSPEED_MPS = _core.MAX_AIRSPEED_MPS
_MAX_PITCH_RATE_RADPS = _core.MAX_PITCH_RATE_RADPS


_BEFORE_RESET = "step() before reset(): call reset() first"
_AFTER_END = "step() after the episode ended (terminated or truncated): call reset()"


def _read_only(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """``step()`` before the first ``reset()``, or after the episode ended (terminated or
    truncated) without a ``reset()``: Gymnasium's ``ResetNeeded``, also a ``RuntimeError``."""


def _check_keys(name: str, d: Dict[str, Any], allowed) -> None:
    if not isinstance(d, dict):
        raise TypeError(f"{name}: expected a dict, got {type(d).__name__}")
    for k in d:
        if k not in allowed:
            raise ValueError(f"{name}: unknown key {k!r}; expected one of {', '.join(allowed)}")


def _show(v: Any) -> str:
    r = repr(v)
    return f"{type(v).__name__} {r if len(r) <= 40 else r[:40] + '...'}"


def _finite(name: str, v: Any, lo: float = -np.inf, hi: float = np.inf) -> float:
    """``v`` as a float: a Python or numpy int or float (not a bool, a complex number, a
    string or an array), finite and within ``[lo, hi]``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number (int or float), got {_show(v)}")
    try:
        f = float(v)
    except OverflowError:
        f = float("inf") if v > 0 else float("-inf")
    if not (np.isfinite(f) and lo <= f <= hi):
        raise ValueError(f"{name}: expected a finite number between {lo} and {hi}, got {v}")
    return f


def _integer(name: str, v: Any, lo: int, hi: Optional[int] = None) -> int:
    """``v`` as an int: a Python or numpy integer (not a bool or a float), within
    ``[lo, hi]``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name}: expected an integer, got {_show(v)}")
    if v < lo or (hi is not None and v > hi):
        raise ValueError(f"{name}: expected an integer from {lo}" + (f" to {hi}" if hi is not None else "") + f", got {v}")
    return int(v)


def _flag(name: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {_show(v)}")
    return bool(v)


def _seed(seed: Any) -> Optional[int]:
    """A reset's seed: None or a non-negative integer (Gymnasium's rule), checked here so
    the error names it."""
    return None if seed is None else _integer("seed", seed, 0)


def _real_array(name: str, x: Any, shapes: Tuple[Tuple[int, ...], ...]) -> np.ndarray:
    """``x`` as a float64 array of one of ``shapes``: real numbers only (a float or
    integer dtype; bool, complex, object and string arrays are refused, not cast)."""
    try:
        a = np.asarray(x)
    except (ValueError, TypeError) as e:
        raise TypeError(f"{name}: expected an array of real numbers, got {_show(x)} ({e})") from None
    if a.dtype.kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers (a float or integer array), got dtype {a.dtype}")
    if a.shape not in shapes:
        raise ValueError(f"{name}: expected shape {' or '.join(str(s) for s in shapes)}, got {a.shape}")
    return a.astype(np.float64)


def _final_infos(infos: Dict[str, Any], obs: np.ndarray, done: np.ndarray, key: str, values: np.ndarray) -> None:
    """The SAME_STEP autoreset's entries for the sub-environments that ended (mask
    ``done``): their last observations and how they ended (``final_info[key]``)."""
    final_obs = np.empty(len(done), dtype=object)
    final_obs[np.flatnonzero(done)] = list(obs[done])
    infos["final_obs"] = final_obs
    infos["_final_obs"] = done
    infos["final_info"] = {key: values, "_" + key: done}
    infos["_final_info"] = done


class _AltitudeHoldCore:
    """What the single and the vector environment share: the batch, the spaces, resets."""

    def _setup(
        self,
        num_envs: int,
        model,
        trim_duty_pct: float,
        target_airspeed_mps: Optional[float],
        max_dz_m: float,
        max_episode_steps: int,
        step_s: float,
        substeps: int,
        init_noise: Optional[Dict[str, float]],
        domain_randomization: Optional[Dict[str, float]],
    ) -> None:
        from . import _model, trim

        self.model = _model(model)
        lo, hi = self.model.duty_range_pct
        self._trim_duty_pct = _finite("trim_duty_pct", trim_duty_pct, lo, hi)
        self._trim = trim(self._trim_duty_pct, self.model)
        self._default_airspeed_mps = (
            self._trim["airspeed_mps"]
            if target_airspeed_mps is None
            else _finite("target_airspeed_mps", target_airspeed_mps, 0.0, _MAX_AIRSPEED_MPS)
        )
        max_episode_steps = _integer("max_episode_steps", max_episode_steps, 1, 2**32 - 1)
        max_dz_m = _finite("max_dz_m", max_dz_m, 0.0, _MAX_POSITION_M)
        # Bounds of the start's noise: inside the altitude band (a start outside it ends at
        # its first step), airspeed not reversed, pitch within a half turn, pitch rate
        # within the divergence bound.
        noise_hi = {
            "dz_m": max_dz_m,
            "airspeed_mps": self._trim["airspeed_mps"],
            "pitch_deg": 180.0,
            "q_dps": float(np.rad2deg(_MAX_PITCH_RATE_RADPS)),
        }
        noise = dict(_DEFAULT_INIT_NOISE)
        if init_noise is not None:
            _check_keys("init_noise", init_noise, _INIT_NOISE_KEYS)
            for k, v in init_noise.items():
                noise[k] = _finite(f"init_noise[{k!r}]", v, 0.0, noise_hi[k])
        self._noise = noise
        self._dr = {}
        if domain_randomization is not None:
            _check_keys("domain_randomization", domain_randomization, _DR_KEYS)
            for k, v in domain_randomization.items():
                self._dr[k] = _finite(f"domain_randomization[{k!r}]", v, 0.0, 0.9)
        self._batch = _core.Batch(
            self.model,
            num_envs,
            step_s=step_s,
            substeps=substeps,
            max_dz_m=max_dz_m,
            max_steps=max_episode_steps,
        )
        self._batch.target_airspeed_mps[:] = self._default_airspeed_mps
        self._reset_needed: Optional[str] = _BEFORE_RESET
        self.dt = self._batch.control_period_s
        self._duty_lo = np.float32(lo)
        self._duty_hi = np.float32(hi)
        self._single_action_space = spaces.Box(
            low=np.array([lo], np.float32), high=np.array([hi], np.float32), dtype=np.float32
        )
        self._single_observation_space = spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float32)

    def _reset_envs(self, idx: np.ndarray, rng: np.random.Generator, options: Optional[dict]) -> None:
        t = self._trim
        k = len(idx)
        nz = self._noise
        dz = rng.uniform(-nz["dz_m"], nz["dz_m"], k)
        v0 = t["airspeed_mps"]
        scale = 1.0 + rng.uniform(-nz["airspeed_mps"], nz["airspeed_mps"], k) / v0
        theta = np.deg2rad(t["pitch_deg"] + rng.uniform(-nz["pitch_deg"], nz["pitch_deg"], k))
        q = np.deg2rad(rng.uniform(-nz["q_dps"], nz["q_dps"], k))
        tz = np.zeros(k)
        tv = np.full(k, self._default_airspeed_mps)
        if options is not None:
            _check_keys("options", options, _RESET_OPTIONS)
            if "target_z_m" in options:
                tz[:] = _finite("options['target_z_m']", options["target_z_m"], -_MAX_POSITION_M, _MAX_POSITION_M)
            if "target_airspeed_mps" in options:
                tv[:] = _finite("options['target_airspeed_mps']", options["target_airspeed_mps"], 0.0, _MAX_AIRSPEED_MPS)
        states = np.empty((k, 6))
        states[:, 0] = 0.0
        states[:, 1] = tz + dz
        states[:, 2] = t["u_mps"] * scale
        states[:, 3] = t["w_mps"] * scale
        states[:, 4] = theta
        states[:, 5] = q
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        b = self._batch
        b.target_z_m[idx] = tz
        b.target_airspeed_mps[idx] = tv
        if self._dr:
            m = self.model
            def draw(key, base):
                f = self._dr.get(key, 0.0)
                return base * (1.0 + rng.uniform(-f, f, k)) if f > 0 else np.full(k, base)
            b.set_bodies(
                idx,
                draw("mass_kg", m.mass_kg),
                draw("iyy_kgm2", m.iyy_kgm2),
                draw("pitch_damping_per_s", m.pitch_damping_per_s),
            )
        b.set_states(idx, states)

    @property
    def trim_duty_pct(self) -> float:
        """The trim the episodes start near, percent (fixed at construction)."""
        return self._trim_duty_pct

    def _setpoint(self, name: str, arr: np.ndarray, value: Any, lo: float, hi: float) -> None:
        n = arr.shape[0]
        if not self._single and isinstance(value, (np.ndarray, list, tuple)):
            v = _real_array(name, value, ((n,),))
            bad = np.flatnonzero(~(np.isfinite(v) & (v >= lo) & (v <= hi)))
            if bad.size:
                raise ValueError(
                    f"{name}: element {int(bad[0])} is {v[bad[0]]}; expected finite numbers between {lo} and {hi}"
                )
            arr[:] = v
        else:
            arr[:] = _finite(name, value, lo, hi)

    @property
    def target_z_m(self):
        """The altitude set-point of the running episode, m (an (n,) read-only array for
        the vector environment). Settable, checked: finite, within +-10 km. A reset sets
        it again from its options (default 0 m)."""
        v = self._batch.target_z_m
        return float(v[0]) if self._single else _read_only(v)

    @target_z_m.setter
    def target_z_m(self, value) -> None:
        self._setpoint("target_z_m", self._batch.target_z_m, value, -_MAX_POSITION_M, _MAX_POSITION_M)

    @property
    def target_airspeed_mps(self):
        """The airspeed set-point of the running episode, m/s (an (n,) read-only array for
        the vector environment). Settable, checked: finite, 0 to 50 m/s. A reset sets it
        again from its options (default: the constructor's ``target_airspeed_mps``, else the
        trim airspeed)."""
        v = self._batch.target_airspeed_mps
        return float(v[0]) if self._single else _read_only(v)

    @target_airspeed_mps.setter
    def target_airspeed_mps(self, value) -> None:
        self._setpoint("target_airspeed_mps", self._batch.target_airspeed_mps, value, 0.0, _MAX_AIRSPEED_MPS)


class AltitudeHoldEnv(_AltitudeHoldCore, gym.Env):
    """``ornithopter/AltitudeHold-v0``: hold altitude and airspeed with the duty cycle.
    See the module docstring for the spaces, reward, termination and options."""

    metadata = {"render_modes": [], "render_fps": 100}

    def __init__(
        self,
        model=None,
        *,
        trim_duty_pct: float = 85.0,
        target_airspeed_mps: Optional[float] = None,
        max_dz_m: float = 1.0,
        max_episode_steps: int = 1000,
        step_s: float = 0.001,
        substeps: int = 10,
        init_noise: Optional[Dict[str, float]] = None,
        domain_randomization: Optional[Dict[str, float]] = None,
        render_mode: Optional[str] = None,
    ):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")
        self._single = True
        self._setup(1, model, trim_duty_pct, target_airspeed_mps, max_dz_m, max_episode_steps,
                    step_s, substeps, init_noise, domain_randomization)
        self.action_space = self._single_action_space
        self.observation_space = self._single_observation_space
        self._duty = np.zeros(1)
        self._idx = np.zeros(1, np.int64)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=_seed(seed))
        self._reset_envs(self._idx, self.np_random, options)
        self._reset_needed = None
        return self._batch.obs[0].copy(), {"status": 0}

    def step(self, action):
        if self._reset_needed:
            raise ResetNeeded(self._reset_needed)
        d = float(_real_array("action", action, ((1,), ())).reshape(-1)[0])
        if not (np.isfinite(d) and self._duty_lo <= d <= self._duty_hi):
            raise ValueError(
                f"action: expected a finite duty_pct in the action space [{self._duty_lo}, {self._duty_hi}] %, got {d}"
            )
        self._duty[0] = d
        b = self._batch
        b.step(self._duty)
        info = {"status": int(b.status[0])}
        term, trunc = bool(b.terminated[0]), bool(b.truncated[0])
        if term or trunc:
            self._reset_needed = _AFTER_END
        return (b.obs[0].copy(), float(b.reward[0]), term, trunc, info)


class AltitudeHoldVectorEnv(_AltitudeHoldCore, gym.vector.VectorEnv):
    """The native vector version of AltitudeHold-v0: ``num_envs`` vehicles in one Rust
    batch, stepped in one call with the GIL released. Autoreset mode ``SAME_STEP``: a
    finished sub-environment is reset inside the step that finished it; its last
    observation is in ``info["final_obs"]`` (mask ``info["_final_obs"]``)."""

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1024,
        model=None,
        *,
        trim_duty_pct: float = 85.0,
        target_airspeed_mps: Optional[float] = None,
        max_dz_m: float = 1.0,
        max_episode_steps: int = 1000,
        step_s: float = 0.001,
        substeps: int = 10,
        init_noise: Optional[Dict[str, float]] = None,
        domain_randomization: Optional[Dict[str, float]] = None,
    ):
        num_envs = _integer("num_envs", num_envs, 1)
        self._single = False
        self._setup(num_envs, model, trim_duty_pct, target_airspeed_mps, max_dz_m, max_episode_steps,
                    step_s, substeps, init_noise, domain_randomization)
        self.num_envs = int(num_envs)
        self.single_action_space = self._single_action_space
        self.single_observation_space = self._single_observation_space
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self._all = np.arange(self.num_envs, dtype=np.int64)
        self._np_random = None

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        seed = _seed(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        elif self._np_random is None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random()
        self._reset_envs(self._all, self._np_random, options)
        self._options = options
        self._reset_needed = None
        return self._batch.obs.copy(), {}

    def step(self, actions):
        if self._reset_needed:
            raise ResetNeeded(self._reset_needed)
        n = self.num_envs
        duty = _real_array("actions", actions, ((n, 1), (n,))).reshape(n)
        if not (np.all(duty >= self._duty_lo) and np.all(duty <= self._duty_hi)):
            bad = int(np.flatnonzero(~((duty >= self._duty_lo) & (duty <= self._duty_hi)))[0])
            raise ValueError(
                f"actions: element {bad} is {duty[bad]}; expected finite duties in the action space [{self._duty_lo}, {self._duty_hi}] %"
            )
        b = self._batch
        b.step(duty)
        obs = b.obs.copy()
        reward = b.reward.astype(np.float64)
        term = b.terminated.copy()
        trunc = b.truncated.copy()
        infos: Dict[str, Any] = {}
        done = term | trunc
        if done.any():
            idx = np.flatnonzero(done)
            _final_infos(infos, obs, done, "status", b.status.copy())
            opts = self._options if self._options else None
            self._reset_envs(idx, self._np_random, opts)
            obs[idx] = b.obs[idx]
        return obs, reward, term, trunc, infos


class WindowEnv(gym.Env):
    """``ornithopter/Window-v0`` (2-D, yaw plane) and ``ornithopter/Window3d-v0`` (3-D body):
    the camera-guided window traversal of the report's Chapter 4 with the agent as the
    ground station's guidance law. One step is one guidance period (0.1 s at the default
    10 Hz); the flight itself (camera frames, pixel noise, latencies, lost tracking, the
    window, the walls) is the study's, flown by the library.

    - observation (float32): ``[image_angle_rad, previous_image_angle_rad, frame_age_s,
      has_frame, heading_command_rad, time_s]`` in 2-D: the vehicle's angle in the latest
      camera frame that has arrived (right positive), the one of the frame before it,
      how old the latest is (s), 1 once a frame has arrived, the last command sent (rad),
      time since launch (s). 3-D appends ``[elevation_rad, previous_elevation_rad,
      duty_pct]``. The station has no range: the camera gives angles only.
    - action (float32): ``[heading_command_deg]`` within the scenario's
      ``guidance.max_command_deg`` of the approach heading (0); 3-D adds ``duty_pct``
      within the 3-D parameters' ``min_duty_pct`` to ``max_duty_pct``. Commands reach the
      vehicle after the radio latency. Out-of-space or NaN actions raise ``ValueError``.
    - reward: +1 on going through the window, -1 on any other end (missed, wall,
      left_view; in 3-D also low, high, floor, ceiling, diverged), 0 otherwise.
    - terminated: the flight ended (``info["outcome"]`` names how); truncated: the
      scenario's time limit (``study.max_flight_s``, outcome ``timeout``).
    - reset: a start cell, launch heading and launch noise drawn as the Monte Carlo study
      draws them (seeded); options: ``noise`` (bool, default True: launch and pixel
      noise); any other key raises ``ValueError``.
    - ``overrides``: scenario settings as the CLI's ``--set`` (``"camera.latency_s=0.2"``;
      3-D parameters as ``window3d.KEY=VALUE``).
    """

    metadata = {"render_modes": []}

    def __init__(self, three_d: bool = False, *, model=None, scenario=None, overrides=(), render_mode=None):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")
        if isinstance(overrides, str):
            raise TypeError("overrides: expected a list of 'section.key=value' strings, got one string")
        self.three_d = _flag("three_d", three_d)
        # The vector environment's engine with one environment: one code path for both.
        self._task = _core.WindowTaskBatch(1, self.three_d, model, scenario, overrides)
        self._names = [None] + list(self._task.outcome_names)
        lo = np.array(self._task.action_low, np.float32)
        hi = np.array(self._task.action_high, np.float32)
        self.action_space = spaces.Box(lo, hi, dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self._task.obs_len,), dtype=np.float32)
        self.dt = self._task.period_s
        self._lo, self._hi = lo, hi
        self._reset_needed: Optional[str] = _BEFORE_RESET

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=_seed(seed))
        noise = True
        if options is not None:
            _check_keys("options", options, ("noise",))
            noise = _flag("options['noise']", options.get("noise", True))
        s = int(self.np_random.integers(0, 2**63 - 1))
        obs = self._task.reset([0], [s], noise)[0]
        self._reset_needed = None
        return obs, {"position_m": self._task.positions_m[0]}

    def step(self, action):
        if self._reset_needed:
            raise ResetNeeded(self._reset_needed)
        n = self.action_space.shape[0]
        a = _real_array("action", action, ((n,),))
        if not (np.all(np.isfinite(a)) and np.all(a >= self._lo) and np.all(a <= self._hi)):
            raise ValueError(f"action: expected finite values in the action space [{self._lo}, {self._hi}], got {a}")
        obs, reward, term, trunc, code = self._task.step(a.reshape(1, n).astype(np.float64))
        term, trunc = bool(term[0]), bool(trunc[0])
        if term or trunc:
            self._reset_needed = _AFTER_END
        info = {"outcome": self._names[int(code[0])], "position_m": self._task.positions_m[0]}
        return obs[0], float(reward[0]), term, trunc, info


class WindowVectorEnv(gym.vector.VectorEnv):
    """The native vector version of ``ornithopter/Window-v0`` (``three_d=False``) and
    ``ornithopter/Window3d-v0`` (``three_d=True``; also :class:`Window3dVectorEnv`):
    ``num_envs`` window tasks in one Rust object, stepped in one call with the GIL released
    and the environments spread over the rayon threads. Spaces, reward, termination,
    options and ``overrides`` are :class:`WindowEnv`'s, batched.

    - seeding: ``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i`` (a list of
      ``num_envs`` seeds gives each its own), so sub-environment ``i`` flies the episodes a
      :class:`WindowEnv` reset with ``seed=s + i`` flies, autoresets included (each draws
      its next launch from its own generator).
    - autoreset mode ``SAME_STEP``: a finished sub-environment is reset inside the step
      that finished it; its last observation is in ``info["final_obs"]`` (mask
      ``info["_final_obs"]``) and how it ended in ``info["final_info"]["outcome"]``.
    - ``info["position_m"]``: every vehicle's position, (n, 2) in 2-D, (n, 3) in 3-D, m
      (after an autoreset: the new launch's).
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 64, three_d: bool = False, *, model=None, scenario=None,
                 overrides=(), render_mode=None):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")
        if isinstance(overrides, str):
            raise TypeError("overrides: expected a list of 'section.key=value' strings, got one string")
        self.three_d = _flag("three_d", three_d)
        self._task = _core.WindowTaskBatch(num_envs, self.three_d, model, scenario, overrides)
        self.num_envs = int(self._task.num_envs)
        lo = np.array(self._task.action_low, np.float32)
        hi = np.array(self._task.action_high, np.float32)
        self.single_action_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self._task.obs_len,), dtype=np.float32
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.dt = self._task.period_s
        self._names = np.array([None] + list(self._task.outcome_names), dtype=object)
        self._gens = None
        self._noise = True
        self._all = list(range(self.num_envs))
        self._reset_needed: Optional[str] = _BEFORE_RESET

    def _launch_seeds(self, idx) -> list:
        return [int(self._gens[i].integers(0, 2**63 - 1)) for i in idx]

    def reset(self, *, seed=None, options: Optional[dict] = None):
        n = self.num_envs
        if seed is not None and not isinstance(seed, (int, np.integer)):
            seeds = list(seed) if isinstance(seed, (list, tuple, np.ndarray)) else None
            if seeds is None or len(seeds) != n:
                raise TypeError(f"seed: expected None, an int or a list of {n} ints, got {_show(seed)}")
            self._gens = [gym.utils.seeding.np_random(_seed(s))[0] for s in seeds]
        elif seed is not None:
            s = _seed(seed)
            self._gens = [gym.utils.seeding.np_random(s + i)[0] for i in range(n)]
        elif self._gens is None:
            self._gens = [gym.utils.seeding.np_random()[0] for _ in range(n)]
        noise = True
        if options is not None:
            _check_keys("options", options, ("noise",))
            noise = _flag("options['noise']", options.get("noise", True))
        self._noise = noise
        obs = self._task.reset(self._all, self._launch_seeds(self._all), noise)
        self._reset_needed = None
        return obs, {"position_m": self._task.positions_m}

    def step(self, actions):
        if self._reset_needed:
            raise ResetNeeded(self._reset_needed)
        n, k = self.num_envs, self.single_action_space.shape[0]
        shapes = ((n, k), (n,)) if k == 1 else ((n, k),)
        a = _real_array("actions", actions, shapes).reshape(n, k)
        obs, reward, term, trunc, code = self._task.step(np.ascontiguousarray(a, dtype=np.float64))
        infos: Dict[str, Any] = {}
        done = term | trunc
        if done.any():
            idx = np.flatnonzero(done)
            _final_infos(infos, obs, done, "outcome", self._names[code])
            ids = [int(i) for i in idx]
            obs = self._task.reset(ids, self._launch_seeds(ids), self._noise)
        infos["position_m"] = self._task.positions_m
        return obs, reward, term, trunc, infos


class Window3dVectorEnv(WindowVectorEnv):
    """:class:`WindowVectorEnv` with the 3-D body (``ornithopter/Window3d-v0``)."""

    def __init__(self, num_envs: int = 64, *, model=None, scenario=None, overrides=(), render_mode=None):
        super().__init__(num_envs, True, model=model, scenario=scenario, overrides=overrides,
                         render_mode=render_mode)


class SB3VecEnv:
    """Adapts :class:`AltitudeHoldVectorEnv` or :class:`WindowVectorEnv` to stable-baselines3's ``VecEnv`` protocol
    (``reset() -> obs``, ``step_async``/``step_wait -> obs, rewards, dones, infos``, a list
    of dicts with ``terminal_observation`` and ``TimeLimit.truncated``). stable-baselines3
    rejects Gymnasium ``VectorEnv``s, hence this. Use :func:`make_sb3_vec_env` to get a
    subclass of SB3's ``VecEnv`` when stable-baselines3 is installed."""

    def __init__(self, venv):
        if not isinstance(venv, (AltitudeHoldVectorEnv, WindowVectorEnv)):
            raise TypeError(
                f"venv: expected an ornithopter.envs.AltitudeHoldVectorEnv or WindowVectorEnv, got {_show(venv)}"
            )
        self.venv = venv
        self.num_envs = venv.num_envs
        self.observation_space = venv.single_observation_space
        self.action_space = venv.single_action_space
        self._actions = None
        self._seed: Optional[int] = None
        self.render_mode = None

    def seed(self, seed: Optional[int] = None):
        self._seed = seed
        return [seed] * self.num_envs

    def reset(self):
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        return obs

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        n, k = self.num_envs, self.action_space.shape[0]
        shapes = ((n, k), (n,)) if k == 1 else ((n, k),)
        actions = _real_array("actions", self._actions, shapes).reshape(n, k)
        obs, rew, term, trunc, info = self.venv.step(actions)
        dones = term | trunc
        infos = [{} for _ in range(self.num_envs)]
        if dones.any():
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
        return obs, rew.astype(np.float32), dones, infos

    def step(self, actions):
        self.step_async(actions)
        return self.step_wait()

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.venv, method_name)(*args, **kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def get_images(self):
        return [None] * self.num_envs

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices


def make_sb3_vec_env(venv):
    """An instance of a subclass of ``stable_baselines3.common.vec_env.VecEnv`` over
    ``venv`` (needs stable-baselines3: ``pip install stable-baselines3``)."""
    try:
        from stable_baselines3.common.vec_env import VecEnv
    except ImportError as e:
        raise ImportError("make_sb3_vec_env needs stable-baselines3: pip install stable-baselines3") from e

    class _Adapter(SB3VecEnv, VecEnv):
        def __init__(self, v):
            SB3VecEnv.__init__(self, v)
            VecEnv.__init__(self, v.num_envs, v.single_observation_space, v.single_action_space)

    return _Adapter(venv)


def register_envs() -> None:
    """Registers the environments (done on ``import ornithopter``)."""
    if "ornithopter/AltitudeHold-v0" not in gym.registry:
        gym.register(
            id="ornithopter/AltitudeHold-v0",
            entry_point="ornithopter.envs:AltitudeHoldEnv",
            vector_entry_point="ornithopter.envs:AltitudeHoldVectorEnv",
            max_episode_steps=None,
        )
    if "ornithopter/Window-v0" not in gym.registry:
        gym.register(id="ornithopter/Window-v0", entry_point="ornithopter.envs:WindowEnv",
                     vector_entry_point="ornithopter.envs:WindowVectorEnv", kwargs={"three_d": False})
    if "ornithopter/Window3d-v0" not in gym.registry:
        gym.register(id="ornithopter/Window3d-v0", entry_point="ornithopter.envs:WindowEnv",
                     vector_entry_point="ornithopter.envs:WindowVectorEnv", kwargs={"three_d": True})
