from typing import Any, Dict, Optional, Sequence, Tuple, Union

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from . import Model

class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """step() before reset() or after the episode ended."""

class AltitudeHoldEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    def __init__(
        self,
        model: Optional[Model] = None,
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
    ) -> None: ...
    @property
    def trim_duty_pct(self) -> float: ...
    target_z_m: float
    """The running episode's altitude set-point, m (checked on set)."""
    target_airspeed_mps: float
    """The running episode's airspeed set-point, m/s (checked on set)."""

class AltitudeHoldVectorEnv(gym.vector.VectorEnv):
    def __init__(
        self,
        num_envs: int = 1024,
        model: Optional[Model] = None,
        *,
        trim_duty_pct: float = 85.0,
        target_airspeed_mps: Optional[float] = None,
        max_dz_m: float = 1.0,
        max_episode_steps: int = 1000,
        step_s: float = 0.001,
        substeps: int = 10,
        init_noise: Optional[Dict[str, float]] = None,
        domain_randomization: Optional[Dict[str, float]] = None,
    ) -> None: ...
    @property
    def trim_duty_pct(self) -> float: ...
    @property
    def target_z_m(self) -> npt.NDArray[np.float64]:
        """(n,) read-only; set with a number or an (n,) array (checked)."""
    @target_z_m.setter
    def target_z_m(self, value: npt.ArrayLike) -> None: ...
    @property
    def target_airspeed_mps(self) -> npt.NDArray[np.float64]:
        """(n,) read-only; set with a number or an (n,) array (checked)."""
    @target_airspeed_mps.setter
    def target_airspeed_mps(self, value: npt.ArrayLike) -> None: ...

class WindowEnv(gym.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    three_d: bool
    def __init__(
        self,
        three_d: bool = False,
        *,
        model: Optional[Model] = None,
        scenario: Optional[str] = None,
        overrides: Sequence[str] = (),
        render_mode: Optional[str] = None,
    ) -> None: ...

class WindowVectorEnv(gym.vector.VectorEnv):
    three_d: bool
    dt: float
    def __init__(
        self,
        num_envs: int = 64,
        three_d: bool = False,
        *,
        model: Optional[Model] = None,
        scenario: Optional[str] = None,
        overrides: Sequence[str] = (),
        render_mode: Optional[str] = None,
    ) -> None: ...

class Window3dVectorEnv(WindowVectorEnv):
    def __init__(
        self,
        num_envs: int = 64,
        *,
        model: Optional[Model] = None,
        scenario: Optional[str] = None,
        overrides: Sequence[str] = (),
        render_mode: Optional[str] = None,
    ) -> None: ...

class SB3VecEnv:
    num_envs: int
    def __init__(self, venv: Union[AltitudeHoldVectorEnv, WindowVectorEnv]) -> None: ...
    def reset(self) -> npt.NDArray[np.float32]: ...
    def step_async(self, actions: npt.ArrayLike) -> None: ...
    def step_wait(self) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.bool_], list]: ...
    def close(self) -> None: ...

def make_sb3_vec_env(venv: Union[AltitudeHoldVectorEnv, WindowVectorEnv]) -> Any: ...
def register_envs() -> None: ...
