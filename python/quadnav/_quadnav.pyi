"""Type stubs of the Rust extension module (python/src/lib.rs)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Vec3 = Sequence[float]

class QuadnavError(ValueError):
    """A quadnav error; the message is the one the CLI prints."""

OBS_LAYOUT: Dict[str, Any]

class Scenario:
    """A scenario: world, vehicle, mission, planner and controller settings."""

    @staticmethod
    def load(path: _Path, set: Optional[Dict[str, Any]] = None) -> Scenario:
        """Loads a scenario file; `set` overrides dotted keys first (as `--set`)."""
    @staticmethod
    def from_toml(text: str, path: _Path = "scenario.toml") -> Scenario:
        """From TOML text; relative paths resolve against `path`'s folder."""
    @staticmethod
    def from_json(text: str, path: _Path = "scenario.toml") -> Scenario:
        """From JSON text of the scenario file's structure."""
    @staticmethod
    def from_dict(table: Dict[str, Any], path: _Path = "scenario.toml") -> Scenario:
        """From a dict of the scenario file's structure."""
    @property
    def name(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def path(self) -> str: ...
    @property
    def dt(self) -> float:
        """The plant's step, s."""
    @property
    def start(self) -> List[float]: ...
    @property
    def goal(self) -> List[float]: ...
    def to_json(self) -> str:
        """The resolved scenario (defaults filled in) as JSON text."""
    def to_dict(self) -> Dict[str, Any]:
        """The resolved scenario as a dict."""
    def summary(self) -> str:
        """What `quadnav check` prints."""
    def world_json(self) -> str:
        """The world as `quadnav world --json` prints it."""

def plan(scenario: Scenario, planner: Optional[str] = None, seed: Optional[int] = None) -> Dict[str, Any]: ...
def run_episode(
    scenario: Scenario, controller: str = "mpc", seed: Optional[int] = None, randomize_phases: bool = False
) -> Dict[str, Any]: ...
def sweep_json(
    path: _Path, seeds: int, vary: Sequence[str] = ..., controller: str = "mpc", threads: Optional[int] = None
) -> str: ...
def sweep_shard(
    path: _Path,
    seeds: int,
    index: int,
    count: int,
    vary: Sequence[str] = ...,
    controller: str = "mpc",
    threads: Optional[int] = None,
) -> Tuple[str, str, str]:
    """Shard `index` of `count`: the texts of its manifest.json, rows.csv and episodes.csv."""
def sweep_merge(dirs: Sequence[_Path], out: _Path, force: bool = False) -> str:
    """Merges shard folders into `out`; returns summary.json's text."""
def built_scenarios_dir() -> str: ...
def version() -> str: ...

class Controller:
    """quadnav's planner and controller for another simulator, in-process (`quadnav serve`'s
    session without the pipe)."""

    def __init__(self, scenario: Union[Scenario, _Path, Dict[str, Any]], controller: str = "mpc", attitude_substeps: int = 1, seed: Optional[int] = None) -> None: ...
    def step(
        self,
        t: float,
        pos: _Vec3,
        quat_xyzw: Sequence[float],
        vel: _Vec3,
        ang_vel: _Vec3,
        target_pos: Optional[_Vec3] = None,
        target_vel: Optional[_Vec3] = None,
        obstacles: Optional[List[Dict[str, Any]]] = None,
    ) -> Tuple[float, float, float, float]:
        """One update at client time `t`; returns the four rotor speeds, RPM."""
    @property
    def last_reply(self) -> Optional[Dict[str, Any]]:
        """The whole reply of the last step, as `quadnav serve` writes it."""
    @property
    def solve_us(self) -> float:
        """Outer-loop wall time of the last step, µs."""
    @property
    def log(self) -> str: ...

class NavEnvCore:
    def __init__(self, scenario: Scenario, config: Optional[Dict[str, Any]] = None) -> None: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def substeps(self) -> int: ...
    @property
    def episode_seed(self) -> int: ...
    @property
    def time(self) -> float: ...
    def config_json(self) -> str: ...
    def reset(self, seed: Optional[int] = None) -> Tuple[npt.NDArray[np.float32], Dict[str, Any]]: ...
    def step(
        self, action: npt.NDArray[np.float32]
    ) -> Tuple[npt.NDArray[np.float32], float, bool, bool, Dict[str, Any]]: ...
    def reward_terms(self) -> Dict[str, float]: ...
    def state(self) -> Tuple[List[float], List[float], List[float], List[float]]: ...

class VecNavEnvCore:
    def __init__(self, scenario: Scenario, num_envs: int, config: Optional[Dict[str, Any]] = None) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    def reset(self, obs: npt.NDArray[np.float32], seeds: Sequence[Optional[int]]) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.float32],
        obs: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        truncated: npt.NDArray[np.bool_],
    ) -> List[Tuple[int, str]]: ...
    def episode_seeds(self) -> List[int]: ...
