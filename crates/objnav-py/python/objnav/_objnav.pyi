"""Type stubs of objnav's native module (crates/objnav-py/src). Use the Python API of
``objnav`` (make_vec, evaluate, Reward); these classes are its engine."""

from pathlib import Path
from typing import Any

import numpy as np

ACTIONS: list[str]
TERMS: list[str]
GLOVE_DIM: int
REWARD_KINDS: list[str]

class VecCore:
    def __init__(
        self,
        *,
        num_envs: int,
        split: str = "paper",
        part: str = "train",
        scenes: list[str] | None = None,
        episodes: str | Path | None = None,
        generate: tuple[int, int] | None = None,
        cycle: bool = True,
        resolution: int = 300,
        reward: str = '{"kind":"binary"}',
        prior: str | None = None,
        targets: str = "paper",
        max_steps: int | None = None,
        seed: int = 0,
        frames: int = 0,
        data_dir: str | Path | None = None,
        prepared_dir: str | Path | None = None,
        verbose: bool = True,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def nodes(self) -> int: ...
    @property
    def node_names(self) -> list[str]: ...
    @property
    def frames(self) -> int: ...
    @property
    def scenes(self) -> list[str]: ...
    @property
    def episode_count(self) -> int | None: ...
    @property
    def data_dir(self) -> Path: ...
    def reset(
        self,
        obs: dict[str, np.ndarray | None],
        out: dict[str, np.ndarray],
        seed: int | None = None,
        collect: bool = False,
    ) -> None: ...
    def step(
        self,
        actions: np.ndarray,
        obs: dict[str, np.ndarray | None],
        final_obs: dict[str, np.ndarray | None],
        out: dict[str, np.ndarray],
    ) -> None: ...
    def oracle_actions(self, actions: np.ndarray) -> None: ...
    def any_active(self) -> bool: ...
    def describe(self, i: int) -> dict[str, Any]: ...
    def time_native(self, steps: int, seed: int) -> float: ...
    def results_json(self) -> str: ...
    def summary_json(self, metric: str = "actions") -> str: ...

class RandomCore:
    def __init__(self, seed: int) -> None: ...
    def fill(self, actions: np.ndarray) -> None: ...

class RewardCore:
    def __init__(
        self,
        config: str,
        prior: str | None = None,
        split: str = "paper",
        data_dir: str | Path | None = None,
    ) -> None: ...
    def reset(self) -> None: ...
    def step(
        self,
        action: str,
        target: str,
        room: str,
        sightings: list[tuple[int, str, bool, float, float]],
        *,
        success: bool = False,
        terminal: bool | None = None,
        scene: int = 0,
        geodesic: float | None = None,
        moved: float = 0.0,
        state: tuple[int, int, int, int] | None = None,
    ) -> list[tuple[str, float]]: ...

def native_baseline(
    policy: str,
    *,
    num_envs: int = 8,
    seed: int = 1,
    split: str = "paper",
    part: str = "test",
    scenes: list[str] | None = None,
    episodes: str | Path | None = None,
    generate: tuple[int, int] | None = None,
    resolution: int = 300,
    data_dir: str | Path | None = None,
    prepared_dir: str | Path | None = None,
) -> str: ...
