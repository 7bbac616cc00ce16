"""The paper's rewards on data from your own simulator."""

from __future__ import annotations

import json
from typing import Any, Iterable

from . import _objnav


class Reward:
    """One reward (r_bin, r_base, r_depth, r_area, the reference code's, ...) and its memory
    of the current episode.

        r = objnav.Reward("depth")          # r_depth as the paper's text defines it
        r.reset()                           # at every episode start
        terms = r.step("MoveAhead", target="Toaster", room="kitchen",
                       sightings=[{"object": 4, "type": "CounterTop", "visible": True,
                                   "box_area": 0.2, "mean_box_depth": 1.3}])
        total = sum(terms.values())

    ``sightings`` lists every object instance in frame after the step: an index unique within
    the scene, its AI2-THOR type, AI2-THOR's visibility, its box's area as a fraction of the
    frame and the mean depth inside the box (metres). Rewards that need Pr(t | p) read it from
    the shipped data (``prior`` and ``data_dir`` choose another).
    """

    def __init__(
        self,
        reward: str | dict[str, Any] = "binary",
        *,
        prior: dict[str, Any] | None = None,
        split: str = "paper",
        data_dir: str | None = None,
    ):
        from .vector import _reward_json

        self._core = _objnav.RewardCore(
            _reward_json(reward),
            json.dumps(prior) if prior is not None else None,
            split,
            data_dir,
        )

    def reset(self) -> None:
        """Starts a new episode."""
        self._core.reset()

    def step(
        self,
        action: str,
        target: str,
        room: str,
        sightings: Iterable[dict[str, Any]] = (),
        *,
        success: bool = False,
        terminal: bool | None = None,
        scene: int = 0,
        geodesic: float | None = None,
        moved: float = 0.0,
        state: tuple[int, int, int, int] | None = None,
    ) -> dict[str, float]:
        """The reward's terms for one step (``step_penalty``, ``success``,
        ``partial_target``, ``partial_parents``, ``shaping``; their sum is the reward).
        ``success``: a Done while the target is visible; ``terminal``: the episode ends here
        (default: the action is Done); ``geodesic`` / ``moved``: metres, for the privileged
        ``geodesic`` reward; ``state``: ``(x, z, rotation_steps, horizon)`` for the reference
        code's visited-state gate."""
        rows = [
            (
                int(s["object"]),
                str(s["type"]),
                bool(s["visible"]),
                float(s["box_area"]),
                float(s["mean_box_depth"]),
            )
            for s in sightings
        ]
        return dict(
            self._core.step(
                action,
                target,
                room,
                rows,
                success=success,
                terminal=terminal,
                scene=scene,
                geodesic=geodesic,
                moved=moved,
                state=state,
            )
        )
