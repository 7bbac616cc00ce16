"""The Gymnasium vector environment over objnav's Rust core."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv as _GymVectorEnv

from . import _objnav

# 7 x 7 cells of the semantic map (MJOLNIR's object-in-cell fractions).
GRID = 7
_TERMS = len(_objnav.TERMS)


def _reward_json(reward: str | dict[str, Any]) -> str:
    """A reward kind's name (its defaults, the paper's text) or a full ``[reward]`` table."""
    if isinstance(reward, str):
        if reward not in _objnav.REWARD_KINDS:
            raise ValueError(
                f"unknown reward `{reward}` (one of {', '.join(_objnav.REWARD_KINDS)})"
            )
        return json.dumps({"kind": reward})
    if isinstance(reward, dict):
        if "kind" not in reward:
            raise ValueError("a reward table needs a `kind`")
        return json.dumps(reward)
    raise TypeError(f"reward must be a kind name or a dict, not {type(reward).__name__}")


class VectorEnv(_GymVectorEnv):
    """``num_envs`` navigation environments stepped together in Rust, with auto-reset.

    Observations (a dict, one row per environment):

    - ``semantic``: uint8 ``[B, N+1, 7, 7]``, the fraction (x 255) of each 7 x 7 cell covered
      by each of the N = 101 MJOLNIR object types, then "other";
    - ``depth``: float32 ``[B, 7, 7]``, mean depth per cell in metres;
    - ``context``: float32 ``[B, N, 4]``, MJOLNIR's object context per object type: 1 if an
      instance is in frame, the mean x and y of its boxes' edges and the area of their union,
      as fractions of the frame;
    - ``target``: float32 ``[B, 300]``, the target's GloVe vector; ``target_id`` int64 ``[B]``;
    - with ``frames=R``: ``depth_frame`` float32 ``[B, R, R]`` (metres) and ``instance_frame``
      uint16 ``[B, R, R]`` (object index; 65,532 and up are floor, wall, ceiling, miss).

    Actions: ``Discrete(6)``, indices of :data:`objnav.ACTIONS` (MoveAhead, RotateLeft,
    RotateRight, LookUp, LookDown, Done). An episode is *terminated* by Done (successful when
    an instance of the target is visible) and *truncated* at its step limit.

    Auto-reset is Gymnasium's ``SAME_STEP`` mode: where an episode ended, ``step`` returns the
    next episode's first observation, and ``info["final_obs"]`` / ``info["final_info"]`` hold
    the last observation and the result (success, length, optimal length ``L``, SPL, return,
    geodesic metres to the nearest goal and metres travelled) of the one that ended, masked by ``info["_final_obs"]``. ``info`` also has, per
    environment, this step's reward terms (``info["terms"][name]``), ``episode_id``,
    ``optimal_length`` (``L`` of the current episode, -1 when unreachable), ``steps``, and
    ``starts`` (the episode began at this step).

    With ``copy=False`` the observation arrays are the ones Rust writes into: the next step
    overwrites them (fastest; copy what you keep).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, core: Any, copy: bool = True):
        self._core = core
        self.num_envs = core.num_envs
        self.copy = copy
        b, n, f = core.num_envs, core.nodes, core.frames
        single = {
            "semantic": spaces.Box(0, 255, (n + 1, GRID, GRID), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (GRID, GRID), np.float32),
            "context": spaces.Box(0.0, 1.0, (n, 4), np.float32),
            "target": spaces.Box(-np.inf, np.inf, (_objnav.GLOVE_DIM,), np.float32),
            "target_id": spaces.Box(0, np.iinfo(np.int64).max, (), np.int64),
        }
        if f:
            single["depth_frame"] = spaces.Box(0.0, np.inf, (f, f), np.float32)
            single["instance_frame"] = spaces.Box(0, 65535, (f, f), np.uint16)
        self.single_observation_space = spaces.Dict(single)
        self.single_action_space = spaces.Discrete(len(_objnav.ACTIONS))
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, b)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, b)
        self.node_names = core.node_names
        self.scenes = core.scenes
        self._obs = self._new_obs()
        self._final = self._new_obs()
        self._out = {
            "reward": np.zeros(b, np.float32),
            "terminated": np.zeros(b, bool),
            "truncated": np.zeros(b, bool),
            "active": np.zeros(b, bool),
            "starts": np.zeros(b, bool),
            "episode_id": np.zeros(b, np.int64),
            "optimal_length": np.zeros(b, np.int64),
            "steps": np.zeros(b, np.int64),
            "terms": np.zeros((b, _TERMS), np.float32),
            "final_episode_id": np.zeros(b, np.int64),
            "final_success": np.zeros(b, bool),
            "final_length": np.zeros(b, np.int64),
            "final_optimal_length": np.zeros(b, np.int64),
            "final_spl": np.zeros(b, np.float32),
            "final_return": np.zeros(b, np.float32),
            "final_optimal_metres": np.zeros(b, np.float32),
            "final_travelled_metres": np.zeros(b, np.float32),
        }
        self._actions = np.zeros(b, np.int64)

    def _new_obs(self) -> dict[str, np.ndarray | None]:
        b, n, f = self._core.num_envs, self._core.nodes, self._core.frames
        return {
            "semantic": np.zeros((b, n + 1, GRID, GRID), np.uint8),
            "depth": np.zeros((b, GRID, GRID), np.float32),
            "context": np.zeros((b, n, 4), np.float32),
            "target": np.zeros((b, _objnav.GLOVE_DIM), np.float32),
            "target_id": np.zeros(b, np.int64),
            "depth_frame": np.zeros((b, f, f), np.float32) if f else None,
            "instance_frame": np.zeros((b, f, f), np.uint16) if f else None,
        }

    def _view(self, obs: dict[str, np.ndarray | None]) -> dict[str, np.ndarray]:
        out = {k: v for k, v in obs.items() if v is not None}
        return {k: v.copy() for k, v in out.items()} if self.copy else out

    def _info(self, final: bool) -> dict[str, Any]:
        o = self._out
        info: dict[str, Any] = {
            "terms": {name: o["terms"][:, i].copy() for i, name in enumerate(_objnav.TERMS)},
            "episode_id": o["episode_id"].copy(),
            "optimal_length": o["optimal_length"].copy(),
            "steps": o["steps"].copy(),
            "starts": o["starts"].copy(),
            "active": o["active"].copy(),
        }
        if final:
            ended = o["terminated"] | o["truncated"]
            if ended.any():
                info["final_obs"] = {k: v.copy() for k, v in self._view(self._final).items()}
                info["_final_obs"] = ended.copy()
                info["final_info"] = {
                    "success": o["final_success"].copy(),
                    "length": o["final_length"].copy(),
                    "optimal_length": o["final_optimal_length"].copy(),
                    "spl": o["final_spl"].copy(),
                    "return": o["final_return"].copy(),
                    "episode_id": o["final_episode_id"].copy(),
                    "optimal_metres": o["final_optimal_metres"].copy(),
                    "travelled_metres": o["final_travelled_metres"].copy(),
                }
                info["_final_info"] = ended.copy()
        return info

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ):
        """Starts a new episode in every environment. ``seed`` (one int; a list's first
        entry) reseeds the episode sampler, so a seeded reset replays the same episodes."""
        if isinstance(seed, (list, tuple)):
            seed = seed[0] if seed else None
        if seed is not None and seed < 0:
            raise ValueError(f"seed {seed} is negative")
        self._core.reset(self._obs, self._out, seed=seed, collect=bool(options and options.get("collect")))
        return self._view(self._obs), self._info(final=False)

    def step(self, actions):
        """Applies one action per environment (indices of :data:`objnav.ACTIONS`)."""
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"expected {self.num_envs} actions, got shape {a.shape}")
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions must be integers, not {a.dtype}")
        np.copyto(self._actions, a, casting="unsafe")
        self._core.step(self._actions, self._obs, self._final, self._out)
        o = self._out
        return (
            self._view(self._obs),
            o["reward"].copy(),
            o["terminated"].copy(),
            o["truncated"].copy(),
            self._info(final=True),
        )

    def oracle_actions(self) -> np.ndarray:
        """The oracle's action for every environment (a shortest path to a state seeing the
        target, then Done): privileged, for baselines and imitation."""
        out = np.zeros(self.num_envs, np.int64)
        self._core.oracle_actions(out)
        return out

    def describe(self, i: int) -> dict[str, Any]:
        """What environment ``i`` plays: scene, room, target, state, steps, limit, ``L``."""
        return self._core.describe(i)

    def close_extras(self, **kwargs: Any) -> None:
        self._core = None


def make_vec(
    split: str = "paper",
    part: str = "train",
    num_envs: int = 8,
    reward: str | dict[str, Any] = "binary",
    seed: int = 0,
    *,
    scenes: list[str] | None = None,
    episodes: str | None = None,
    resolution: int = 300,
    prior: dict[str, Any] | None = None,
    targets: str = "paper",
    max_steps: int | None = None,
    frames: int = 0,
    copy: bool = True,
    data_dir: str | None = None,
    prepared_dir: str | None = None,
    verbose: bool = True,
) -> VectorEnv:
    """A Gymnasium vector environment of ``num_envs`` navigation environments.

    - ``split``: ``paper`` (scenes 1-20 train, 21-30 test), ``savn`` or ``ithor``; ``part``:
      ``train``, ``val`` or ``test``; ``scenes`` names FloorPlans instead.
    - Episodes: the reference's training sampler (seeded by ``seed``, then by
      ``reset(seed=...)``), or with ``episodes`` an episode file of ``objnav episodes``,
      played in order and round again.
    - ``reward``: a kind (``binary`` = r_bin, ``parent`` = r_base, ``depth`` = r_depth, ``area``
      = r_area, ``reference-code``, ``geodesic``, ``potential``, ...; the paper's text by
      default) or a full table such as ``{"kind": "depth", "k": 0.1}``; ``prior`` a
      ``[prior]`` table for Pr(t | p).
    - ``max_steps``: the step limit (default: 30 on the training part, as the reference trains;
      100, 200 in living rooms, elsewhere and for episode files).
    - ``resolution``: the rendering the observations are computed from (prepared once per
      scene into ``prepared_dir``, objnav's cache folder by default); ``frames=R`` adds depth
      and instance frames of R x R pixels (rendered every step: slower).
    - ``data_dir``: your own AI2-THOR dumps; by default the iTHOR data shipped inside objnav.
    """
    core = _objnav.VecCore(
        num_envs=num_envs,
        split=split,
        part=part,
        scenes=scenes,
        episodes=episodes,
        resolution=resolution,
        reward=_reward_json(reward),
        prior=json.dumps(prior) if prior is not None else None,
        targets=targets,
        max_steps=max_steps,
        seed=seed,
        frames=frames,
        data_dir=data_dir,
        prepared_dir=prepared_dir,
        verbose=verbose,
    )
    return VectorEnv(core, copy=copy)
