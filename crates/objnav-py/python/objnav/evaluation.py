"""The paper's evaluation protocol with a Python policy: every episode of a fixed set played
once (step limits 100, 200 in living rooms), success rate and SPL over all episodes and over
those with an optimal length ``L >= 5``, and per room type."""

from __future__ import annotations

import json
import sys
from typing import Any, Callable

import numpy as np

from . import _objnav
from .vector import VectorEnv

#: A policy: ``policy(obs, starts) -> actions``; ``starts[i]`` is true where environment
#: ``i``'s episode began with this observation (a recurrent policy resets its state there).
Policy = Callable[[dict[str, np.ndarray], np.ndarray], Any]


class RandomPolicy:
    """Uniform over the six actions from a seeded stream: the same stream as
    ``objnav eval --policy random --seed SEED``, so both score the same on the same
    episodes with the same number of environments."""

    def __init__(self, seed: int = 1):
        self._core = _objnav.RandomCore(seed)

    def __call__(self, obs: dict[str, np.ndarray], starts: np.ndarray) -> np.ndarray:
        out = np.zeros(len(starts), np.int64)
        self._core.fill(out)
        return out


class OraclePolicy:
    """A shortest path to the nearest state seeing the target, then Done: the ceiling.
    Privileged: it reads the environment, so it only works inside :func:`evaluate` or with a
    :class:`~objnav.VectorEnv` given to it."""

    def __init__(self, envs: VectorEnv | None = None):
        self.envs = envs

    def __call__(self, obs: dict[str, np.ndarray], starts: np.ndarray) -> np.ndarray:
        if self.envs is None:
            raise RuntimeError("the oracle needs the environments (evaluate() sets them)")
        return self.envs.oracle_actions()


def evaluate(
    policy: Policy,
    episodes: str | None = None,
    *,
    split: str = "paper",
    part: str = "test",
    scenes: list[str] | None = None,
    per_room: int = 250,
    episode_seed: int = 10,
    num_envs: int = 8,
    reward: str | dict[str, Any] = "binary",
    resolution: int = 300,
    metric: str = "actions",
    data_dir: str | None = None,
    prepared_dir: str | None = None,
    verbose: bool = False,
) -> dict[str, Any]:
    """Plays every episode once with ``policy`` and returns the summary: ``all`` and ``long``
    (``L >= 5``) with ``episodes``, ``success`` and ``spl`` (fractions), and ``per_room``.

    The episodes are those of an episode file (``objnav episodes``), else generated as
    ``objnav eval`` generates them: ``per_room`` per room type over ``part``'s scenes of
    ``split``, seeded by ``episode_seed``. ``metric`` is SPL's path length: ``actions`` (the
    reference's) or ``metres``. Environments run in lockstep, ``num_envs`` at a time; each
    takes the next episode when its own ends. ``verbose`` reports loading and every tenth of
    the episodes on stderr.
    """
    from .vector import _reward_json

    core = _objnav.VecCore(
        num_envs=num_envs,
        split=split,
        part=part,
        scenes=scenes,
        episodes=episodes,
        generate=None if episodes else (per_room, episode_seed),
        cycle=False,
        resolution=resolution,
        reward=_reward_json(reward),
        data_dir=data_dir,
        prepared_dir=prepared_dir,
        verbose=verbose,
    )
    envs = VectorEnv(core, copy=False)
    if isinstance(policy, OraclePolicy) and policy.envs is None:
        policy = OraclePolicy(envs)
    obs, info = envs.reset(options={"collect": True})
    starts = info["starts"]
    total, done, shown = core.episode_count or 0, 0, 0
    while core.any_active():
        actions = np.asarray(policy(obs, starts))
        obs, _, _, _, info = envs.step(actions)
        starts = info["starts"]
        if verbose and "_final_info" in info:
            done += int(info["_final_info"].sum())
            if done * 10 // max(total, 1) > shown:
                shown = done * 10 // max(total, 1)
                print(f"objnav: evaluated {done} of {total} episodes", file=sys.stderr)
    summary = json.loads(core.summary_json(metric))
    summary["results"] = json.loads(core.results_json())
    return summary
