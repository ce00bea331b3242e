"""The peer side of bench_vector_env.py: RotorPy 3.0's single-vehicle step at 100 Hz.

    python -m venv /tmp/rotorvenv && /tmp/rotorvenv/bin/pip install rotorpy==3.0.0
    /tmp/rotorvenv/bin/python crates/ornithopter-py/bench/bench_rotorpy_peer.py

(pip installs it with numpy, scipy and matplotlib in under a minute; its batched simulator
and Gymnasium environment need torch and stable-baselines3, not installed here.)
"""

import time

import numpy as np
from rotorpy.vehicles.crazyflie_params import quad_params
from rotorpy.vehicles.multirotor import Multirotor

v = Multirotor(quad_params, control_abstraction="cmd_motor_speeds")
s = dict(v.initial_state)
hover = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
ctl = {"cmd_motor_speeds": np.full(4, hover)}
for _ in range(5):
    s = v.step(s, ctl, 0.01)
n = 200
t0 = time.perf_counter()
for _ in range(n):
    s = v.step(s, ctl, 0.01)
dt = (time.perf_counter() - t0) / n
print(f"RotorPy 3.0 Multirotor.step (Crazyflie, 100 Hz, scipy solve_ivp): {dt * 1e3:.3f} ms a step, {1 / dt:,.0f} steps/s")
