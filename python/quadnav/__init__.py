"""quadnav from Python: plan and fly a quadrotor through indoor spaces with static and moving
obstacles, in-process.

- :class:`Scenario` — a scenario file (or TOML text, or a dict of the same structure);
- :func:`plan`, :func:`run_episode`, :func:`sweep` — the library (what ``quadnav plan``,
  ``quadnav run`` and ``quadnav sweep`` do), results as dicts and NumPy arrays;
- :class:`Controller` — quadnav's planner and controller inside another simulator, one function
  call per physics step (``quadnav serve`` without the pipe);
- :mod:`quadnav.gym` — Gymnasium environments (``quadnav/Corridor-v0`` …), and ``VecNavEnv``
  stepping N of them in Rust.

Every quadnav error is a :class:`QuadnavError` (a ``ValueError``) carrying the message the CLI
prints for it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

from . import _quadnav
from ._quadnav import Controller, QuadnavError, Scenario

__all__ = [
    "Controller",
    "QuadnavError",
    "Scenario",
    "load",
    "plan",
    "run_episode",
    "scenario_path",
    "scenarios_dir",
    "sweep",
    "__version__",
]

__version__: str = _quadnav.version()

_SUBMODULES = ("gym", "ray")


def __getattr__(name: str) -> Any:
    """``quadnav.gym`` and ``quadnav.ray`` after a plain ``import quadnav``: imported on first
    use (they need gymnasium and ray, which the rest of the package does not)."""
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'quadnav' has no attribute {name!r}")

PathLike = Union[str, "os.PathLike[str]"]


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios: ``$QUADNAV_SCENARIOS`` if set, else the
    ``scenarios/`` folder of the clone this package was built from."""
    env = os.environ.get("QUADNAV_SCENARIOS")
    return Path(env) if env else Path(_quadnav.built_scenarios_dir()).resolve()


def scenario_path(name_or_path: PathLike) -> Path:
    """A scenario file: an existing path as given, else a shipped scenario by name
    (``"corridor"`` → ``scenarios/corridor.toml``)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    folder = scenarios_dir()
    shipped = folder / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
    if shipped.is_file():
        return shipped
    known = sorted(q.stem for q in folder.glob("*.toml")) if folder.is_dir() else []
    raise QuadnavError(
        f"{name_or_path}: no such scenario file, and no shipped scenario of that name in "
        f"{folder} (known: {', '.join(known) or 'none'}; set QUADNAV_SCENARIOS to another folder)"
    )


def load(scenario: Union[Scenario, PathLike, Mapping[str, Any]], set: Optional[Mapping[str, Any]] = None) -> Scenario:
    """A :class:`Scenario` from a Scenario (returned as is), a path or shipped name, or a dict of
    the scenario file's structure. ``set`` overrides dotted keys (``{"planner.rrt.step": 0.5}``)."""
    if isinstance(scenario, Scenario):
        if set:
            raise QuadnavError("`set` applies to a scenario file or dict, not a loaded Scenario")
        return scenario
    if isinstance(scenario, Mapping):
        table = json.loads(json.dumps(scenario))
        for key, value in (set or {}).items():
            cur = table
            parts = key.split(".")
            for part in parts[:-1]:
                cur = cur.setdefault(part, {})
            cur[parts[-1]] = value
        return Scenario.from_json(json.dumps(table))
    return Scenario.load(scenario_path(scenario), dict(set) if set else None)


def plan(
    scenario: Union[Scenario, PathLike, Mapping[str, Any]],
    planner: Optional[str] = None,
    seed: Optional[int] = None,
) -> Dict[str, Any]:
    """Plans the scenario's mission on its static obstacles (``quadnav plan``). ``planner``:
    ``rrt``, ``rrt_connect``, ``rrt_star``, ``prm`` or ``astar`` (default: the scenario's).
    Returns ``raw``, ``shortcut`` and ``smoothed`` paths as (n, 3) arrays, their lengths, the
    clearance, the wall time and the planner's counts."""
    return _quadnav.plan(load(scenario), planner, seed)


def run_episode(
    scenario: Union[Scenario, PathLike, Mapping[str, Any]],
    controller: str = "mpc",
    seed: Optional[int] = None,
    randomize_phases: bool = False,
) -> Dict[str, Any]:
    """Flies one episode (``quadnav run``; with ``randomize_phases=True`` one episode of
    ``quadnav sweep``). Returns ``outcome``, ``metrics`` (as in ``metrics.json``) and
    ``trajectory``: NumPy arrays, one row per control step (``t``, ``pos``, ``vel``, ``ref_pos``,
    ``ref_vel``, ``rpy``, ``rpm``, ``cmd_thrust``, ``solve_time_s``, ``clearance_m``)."""
    return _quadnav.run_episode(load(scenario), controller, seed, randomize_phases)


def sweep(
    scenario: PathLike,
    seeds: int,
    vary: Union[None, Mapping[str, Sequence[Any]], Sequence[str]] = None,
    controller: str = "mpc",
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """Runs ``quadnav sweep``'s episodes in-process: ``seeds`` episodes per combination of the
    ``vary`` values (``{"controller.prediction.model": ["oracle", "constant_velocity"]}`` or
    ``["KEY=V1,V2"]``), on ``threads`` threads. Returns ``rows`` (one dict per episode, the
    columns of ``episodes.csv``) and ``combinations`` (``summary.json``'s)."""
    items = _vary_items(vary)
    return json.loads(_quadnav.sweep_json(scenario_path(scenario), seeds, items, controller, threads))


def _vary_items(vary: Union[None, Mapping[str, Sequence[Any]], Sequence[str]]) -> List[str]:
    """``--vary`` strings from a dict of values (each written as JSON, which TOML reads alike) or
    a list of ``KEY=V1,V2`` strings."""
    if vary is None:
        return []
    if isinstance(vary, Mapping):
        return [f"{k}={','.join(json.dumps(v) for v in vals)}" for k, vals in vary.items()]
    return list(vary)
