"""Gymnasium environments: one drone in one quadnav scenario, stepped one control period (1/48 s:
five 240 Hz plant steps) at a time, with the static and moving obstacles (people included) and the
scenario's goal; and :class:`VecNavEnv`, N of them stepped together in Rust.

Registered ids (``gymnasium.make("quadnav/Corridor-v0")``, ``gymnasium.make_vec(...,
vectorization_mode="vector_entry_point")``): ``quadnav/Corridor-v0``, ``quadnav/Figure8-v0``,
``quadnav/Crowd-v0``, ``quadnav/Blocked-v0``, ``quadnav/Forest-v0``, ``quadnav/Warehouse-v0``,
``quadnav/Office-v0``.

Actions (4 numbers in [-1, 1], ``action=``):

- ``"rpm"``: rotor speeds around hover, rpm_i = hover · (1 + rpm_scale · a_i), rpm_scale 0.05;
- ``"ctbr"``: collective thrust weight · (1 + a_0) and body rates max_rate · a_1..3 (rad/s);
- ``"velocity"``: world velocity max_speed · a_0..2 (m/s) flown by DSLPIDControl, a_3 unused;
- ``"mpc_residual"``: the scenario's MPC flies its reference; the action adds
  hover · residual_scale · a_i RPM to its command.

Observation (float32; ``obs="obstacles"`` with ``nearest`` slots, ``obs="kinematic"`` without
any): position (3), velocity (3), quaternion x y z w (4), body rates (3), reference position minus
position (3), reference velocity (3), goal minus position (3), then per obstacle, nearest first:
nearest surface point minus position (3), its velocity (3), its surface distance (1). Empty slots
read zeros and ``sense_range``. :data:`OBS_LAYOUT` gives the index ranges.

Reward: the sum of weighted terms (``reward={...}`` overrides the defaults): ``progress`` 1.0 per
metre towards the goal, ``tracking`` 0.1 per metre from the reference (subtracted), ``collision``
-10 once on a collision or divergence, ``goal`` +10 once, ``effort`` 0 per |a|² (subtracted),
``alive`` 0 per step. ``terminated`` on collision, divergence or goal; ``truncated`` on the
scenario's time limit. ``info``: ``t``, ``goal_distance_m``, ``tracking_error_m`` and, once the
episode has ended, ``outcome`` (``"reached goal"``, ``"collision"``, ``"diverged"``,
``"time limit"``, ``"completed"``) with ``collision_with``/``at_fault`` or ``reason``.

Domain randomisation flows from the seed: the moving obstacles' phases (``randomize_phases``,
default on), the people, and ``jitter`` (m) of every fixed obstacle in x and y (default 0; the path
is then replanned at every reset).
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from . import _quadnav, load
from ._quadnav import QuadnavError, Scenario

try:  # Gymnasium ≥ 1.1
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP: Any = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - Gymnasium 1.0
    _NEXT_STEP = "NextStep"

__all__ = ["NavEnv", "VecNavEnv", "OBS_LAYOUT", "ENV_IDS"]

#: Index ranges of the observation's parts: ``{"pos": (0, 3), ...}``, and where the obstacle
#: slots start and how long each is.
OBS_LAYOUT: Dict[str, Any] = dict(_quadnav.OBS_LAYOUT)

ScenarioLike = Union[Scenario, str, Mapping[str, Any]]

_ACTIONS = ("rpm", "ctbr", "velocity", "mpc_residual")

_REWARD_TERMS = ("progress", "tracking", "collision", "goal", "effort", "alive")

_SETTINGS = (
    "action",
    "control_hz",
    "nearest",
    "sense_range",
    "reward",
    "randomize_phases",
    "jitter",
    "rpm_scale",
    "max_speed",
    "max_rate",
    "rate_gain",
    "residual_scale",
)


def _config(action: str, obs: str, nearest: int, reward: Optional[Mapping[str, float]], settings: Dict[str, Any]) -> Dict[str, Any]:
    unknown = sorted(set(settings) - set(_SETTINGS))
    if unknown:
        raise QuadnavError(f"env: unknown setting(s) {', '.join(unknown)} (known: {', '.join(_SETTINGS)}, obs)")
    if action not in _ACTIONS:
        raise QuadnavError(f"env: unknown action {action!r} (expected {', '.join(_ACTIONS)})")
    if obs not in ("obstacles", "kinematic"):
        raise QuadnavError(f"env: `obs`: expected \"obstacles\" or \"kinematic\", got {obs!r}")
    cfg: Dict[str, Any] = dict(settings)
    cfg["action"] = action
    cfg["nearest"] = int(nearest) if obs == "obstacles" else 0
    if reward is not None:
        bad = sorted(set(reward) - set(_REWARD_TERMS))
        if bad:
            raise QuadnavError(f"env: `reward`: unknown term(s) {', '.join(bad)} (known: {', '.join(_REWARD_TERMS)})")
        cfg["reward"] = dict(reward)
    return cfg


def _spaces(obs_dim: int) -> Tuple[spaces.Box, spaces.Box]:
    observation = spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
    action = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return observation, action


class NavEnv(gymnasium.Env):
    """One drone in one quadnav scenario (see the module's documentation for the spaces, the
    reward and the settings).

    ``scenario``: a :class:`quadnav.Scenario`, a path, a shipped scenario's name (``"corridor"``)
    or a dict of the scenario file's structure.
    """

    metadata = {"render_modes": [], "render_fps": 48}

    def __init__(
        self,
        scenario: ScenarioLike = "corridor",
        action: str = "rpm",
        obs: str = "obstacles",
        nearest: int = 4,
        reward: Optional[Mapping[str, float]] = None,
        render_mode: Optional[str] = None,
        **settings: Any,
    ) -> None:
        if render_mode is not None:
            raise QuadnavError(f"env: render_mode {render_mode!r} is not supported (quadnav run draws plots)")
        self.render_mode = None
        self.scenario = load(scenario)
        self._core = _quadnav.NavEnvCore(self.scenario, _config(action, obs, nearest, reward, settings))
        self.observation_space, self.action_space = _spaces(self._core.obs_dim)
        self.metadata = {"render_modes": [], "render_fps": float(settings.get("control_hz", 48.0))}

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Starts an episode. With ``seed`` its random choices flow from it; without, from the
        next seed after the last one given (``quadnav sweep``'s episode seeds)."""
        super().reset(seed=seed)
        return self._core.reset(seed)

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """One control period with ``action``; returns (obs, reward, terminated, truncated,
        info)."""
        return self._core.step(np.asarray(action, dtype=np.float32))

    def reward_terms(self) -> Dict[str, float]:
        """The weighted terms of the last step's reward."""
        return self._core.reward_terms()

    def state(self) -> Tuple[List[float], List[float], List[float], List[float]]:
        """The drone's true state: position (m), velocity (m/s), quaternion [x, y, z, w], body
        rates (rad/s)."""
        return self._core.state()

    @property
    def episode_seed(self) -> int:
        """The seed of the current episode."""
        return self._core.episode_seed

    @property
    def time(self) -> float:
        """Simulated time of the episode, s."""
        return self._core.time


class VecNavEnv(VectorEnv):
    """``num_envs`` :class:`NavEnv` of one scenario stepped together in Rust on all cores
    (Gymnasium's ``VectorEnv`` API, next-step autoreset: the step after an episode ends resets
    that environment, ignores its action and returns the first observation with reward 0).

    ``reset(seed=s)`` seeds environment i with ``s + i`` (as Gymnasium's ``SyncVectorEnv``);
    a list seeds each. Observations are written into one float32 buffer of shape
    (num_envs, obs_dim); ``copy=False`` returns that buffer itself (overwritten by the next
    step) instead of a copy.
    """

    metadata = {"autoreset_mode": _NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        scenario: ScenarioLike = "corridor",
        num_envs: int = 1,
        action: str = "rpm",
        obs: str = "obstacles",
        nearest: int = 4,
        reward: Optional[Mapping[str, float]] = None,
        copy: bool = True,
        render_mode: Optional[str] = None,
        **settings: Any,
    ) -> None:
        if render_mode is not None:
            raise QuadnavError(f"env: render_mode {render_mode!r} is not supported")
        self.render_mode = None
        self.scenario = load(scenario)
        self._core = _quadnav.VecNavEnvCore(self.scenario, int(num_envs), _config(action, obs, nearest, reward, settings))
        self.num_envs = self._core.num_envs
        self.copy = copy
        self.single_observation_space, self.single_action_space = _spaces(self._core.obs_dim)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n, d = self.num_envs, self._core.obs_dim
        self._obs = np.zeros((n, d), dtype=np.float32)
        self._rewards = np.zeros(n, dtype=np.float64)
        self._terminated = np.zeros(n, dtype=np.bool_)
        self._truncated = np.zeros(n, dtype=np.bool_)

    def reset(
        self,
        *,
        seed: Union[None, int, Sequence[Optional[int]]] = None,
        options: Optional[Dict[str, Any]] = None,
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds: List[Optional[int]] = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = [None if s is None else int(s) for s in seed]
        if isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
        self._core.reset(self._obs, seeds)
        return (self._obs.copy() if self.copy else self._obs), {}

    def step(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Dict[str, Any]]:
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 4):
            raise QuadnavError(f"env: actions: expected shape ({self.num_envs}, 4), got {a.shape}")
        ended = self._core.step(a, self._obs, self._rewards, self._terminated, self._truncated)
        infos: Dict[str, Any] = {}
        if ended:
            outcome = np.full(self.num_envs, None, dtype=object)
            mask = np.zeros(self.num_envs, dtype=np.bool_)
            for i, label in ended:
                outcome[i] = label
                mask[i] = True
            infos = {"outcome": outcome, "_outcome": mask}
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._rewards.copy(), self._terminated.copy(), self._truncated.copy(), infos

    def episode_seeds(self) -> List[int]:
        """The seed of each environment's current episode."""
        return self._core.episode_seeds()


#: The registered environment ids and their scenarios.
ENV_IDS: Dict[str, str] = {
    "quadnav/Corridor-v0": "corridor",
    "quadnav/Figure8-v0": "figure8",
    "quadnav/Crowd-v0": "crowd",
    "quadnav/Blocked-v0": "blocked",
    "quadnav/Forest-v0": "forest",
    "quadnav/Warehouse-v0": "warehouse",
    "quadnav/Office-v0": "office",
}


def _register() -> None:
    for env_id, name in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="quadnav.gym:NavEnv",
            vector_entry_point="quadnav.gym:VecNavEnv",
            kwargs={"scenario": name},
        )


_register()
