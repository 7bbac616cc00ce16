"""objnav: object-goal navigation in AI2-THOR's iTHOR rooms, with the reward shaping of
"Role of reward shaping in object-goal navigation" (Madhavan, Pal, Christensen, 2022), as a
Gymnasium vector environment stepped in Rust.

    import objnav
    envs = objnav.make_vec(split="paper", part="train", num_envs=8, reward="depth", seed=1)
    obs, info = envs.reset(seed=1)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

- :func:`make_vec`: a :class:`gymnasium.vector.VectorEnv` of ``num_envs`` environments;
- :func:`evaluate`: the paper's evaluation protocol (SR, SPL, ``L >= 5``) with a Python policy;
- :class:`RandomPolicy`, :class:`OraclePolicy`: the floor and the ceiling of every table;
- :class:`Reward`: one of the paper's rewards on your own simulator's data.
"""

from ._objnav import ACTIONS, GLOVE_DIM, REWARD_KINDS, TERMS
from .evaluation import OraclePolicy, RandomPolicy, evaluate
from .rewards import Reward
from .vector import VectorEnv, make_vec

__all__ = [
    "ACTIONS",
    "GLOVE_DIM",
    "REWARD_KINDS",
    "TERMS",
    "OraclePolicy",
    "RandomPolicy",
    "Reward",
    "VectorEnv",
    "evaluate",
    "make_vec",
]
