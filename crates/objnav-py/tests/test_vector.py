"""The vector environment against Gymnasium's VectorEnv contract and objnav's semantics."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import objnav

DONE = objnav.ACTIONS.index("Done")


def make(world, **kw):
    args = {"num_envs": 4, "reward": "depth", "seed": 3, "verbose": False, **world}
    args.update(kw)
    return objnav.make_vec(**args)


def test_spaces_and_shapes(world):
    envs = make(world)
    assert isinstance(envs, VectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.num_envs == 4
    assert envs.single_action_space.n == 6
    assert objnav.ACTIONS == ["MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "Done"]
    obs, info = envs.reset(seed=1)
    assert obs["semantic"].shape == (4, 102, 7, 7) and obs["semantic"].dtype == np.uint8
    assert obs["depth"].shape == (4, 7, 7) and obs["depth"].dtype == np.float32
    assert obs["context"].shape == (4, 101, 4)
    assert obs["target"].shape == (4, objnav.GLOVE_DIM)
    assert envs.observation_space.contains(obs)
    assert envs.single_observation_space.contains({k: np.asarray(v[0]) for k, v in obs.items()})
    assert info["starts"].all() and info["active"].all()
    assert (info["optimal_length"] >= 1).all(), "the sampler draws solvable episodes"
    for _ in range(50):
        actions = envs.action_space.sample()
        obs, reward, terminated, truncated, info = envs.step(actions)
        assert envs.observation_space.contains(obs)
        assert reward.shape == (4,) and reward.dtype == np.float32
        assert terminated.dtype == bool and truncated.dtype == bool
        assert not (terminated & truncated).any()
        # Terminated exactly by Done; the reward is the sum of its terms.
        assert (terminated == (terminated & (actions == DONE))).all()
        total = sum(info["terms"][t] for t in objnav.TERMS)
        np.testing.assert_allclose(total, reward, rtol=1e-5, atol=1e-6)
    # A cell's fractions (units of 1/255, rounded) sum to one cell.
    sums = obs["semantic"].astype(int).sum(axis=1)
    assert (np.abs(sums - 255) <= 51).all(), sums.min()
    # Context column 0 marks the types in frame; their other columns are fractions.
    ctx = obs["context"]
    assert set(np.unique(ctx[:, :, 0])) <= {0.0, 1.0}
    assert ((ctx >= 0) & (ctx <= 1)).all()
    assert (ctx[ctx[:, :, 0] == 0] == 0).all(), "types not in frame are all zeros"
    envs.close()


def test_seeded_runs_are_reproducible(world):
    def run(seed):
        envs = make(world)
        obs, _ = envs.reset(seed=seed)
        rng = np.random.default_rng(0)
        trace = [obs["target_id"].copy()]
        for _ in range(80):
            obs, r, te, tr, info = envs.step(rng.integers(0, 6, size=4))
            trace += [obs["semantic"].sum(axis=(1, 2, 3)), r, te, tr]
        return trace

    a, b, c = run(5), run(5), run(6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))
    # A reset with the same seed replays the same episodes on the same object.
    envs = make(world)
    first, _ = envs.reset(seed=9)
    envs.step(np.zeros(4, np.int64))
    again, _ = envs.reset(seed=9)
    assert all(np.array_equal(first[k], again[k]) for k in first)


def test_autoreset_returns_the_next_episode_and_the_final_observation(world):
    envs = make(world, max_steps=3)
    obs, info = envs.reset(seed=2)
    ids = info["episode_id"].copy()
    rotate = np.full(4, objnav.ACTIONS.index("RotateLeft"))
    for _ in range(2):
        obs, _, te, tr, info = envs.step(rotate)
        assert not (te | tr).any()
    before = obs["semantic"].copy()
    obs, _, te, tr, info = envs.step(rotate)
    # The step limit of 3 truncates every episode at the third action.
    assert tr.all() and not te.any()
    assert info["_final_obs"].all() and info["starts"].all()
    assert (info["final_info"]["length"] == 3).all()
    assert (info["episode_id"] > ids).all()
    # The final observation is the one after the third turn, not the new episode's first.
    assert info["final_obs"]["semantic"].shape == before.shape
    assert (info["steps"] == 0).all()


def test_done_where_the_target_is_visible_succeeds(world):
    envs = make(world)
    envs.reset(seed=4)
    successes = 0
    for _ in range(200):
        obs, r, te, tr, info = envs.step(envs.oracle_actions())
        if "final_info" in info:
            ended = info["_final_info"]
            assert te[ended].all(), "the oracle always ends with Done"
            assert info["final_info"]["success"][ended].all()
            np.testing.assert_array_equal(
                info["final_info"]["length"][ended], info["final_info"]["optimal_length"][ended]
            )
            np.testing.assert_allclose(info["final_info"]["spl"][ended], 1.0)
            fi = info["final_info"]
            # A shortest path in actions travels at least the geodesic metres.
            assert (fi["travelled_metres"][ended] >= fi["optimal_metres"][ended] - 1e-4).all()
            # r_depth pays the success reward of 5 on a successful Done.
            assert (info["terms"]["success"][ended] == 5.0).all()
            successes += ended.sum()
    assert successes > 20


def test_frames_are_rendered_when_asked(world):
    envs = make(world, frames=32, num_envs=2)
    obs, _ = envs.reset(seed=1)
    assert obs["depth_frame"].shape == (2, 32, 32)
    assert obs["instance_frame"].dtype == np.uint16
    assert (obs["depth_frame"] >= 0).all() and (obs["depth_frame"] > 0).any()
    obs2, *_ = envs.step(np.full(2, objnav.ACTIONS.index("RotateRight")))
    assert not np.array_equal(obs["depth_frame"], obs2["depth_frame"])


def test_no_copy_mode_writes_in_place(world):
    envs = make(world, copy=False)
    obs, _ = envs.reset(seed=1)
    held = obs["semantic"]
    obs2, *_ = envs.step(np.full(4, objnav.ACTIONS.index("RotateRight")))
    assert obs2["semantic"] is held


def test_bad_input_is_a_clear_error(world):
    envs = make(world)
    envs.reset(seed=1)
    with pytest.raises(ValueError, match="action 7 of environment 1"):
        envs.step(np.array([0, 7, 0, 0]))
    with pytest.raises(ValueError, match="expected 4 actions"):
        envs.step(np.zeros(3, np.int64))
    with pytest.raises(ValueError, match="unknown reward `dept`"):
        make(world, reward="dept")
    with pytest.raises(ValueError, match="scene `FloorPlan999`"):
        make(world, scenes=["FloorPlan999"])
    with pytest.raises(ValueError, match="split `nope`"):
        make(world, split="nope", scenes=None)
    with pytest.raises(ValueError, match="num_envs 0"):
        make(world, num_envs=0)
    with pytest.raises(ValueError, match="reward"):
        make(world, reward={"kind": "depth", "no_such_field": 1})


def test_gymnasiums_own_wrappers_agree_with_the_final_info(world):
    # RecordEpisodeStatistics reads the autoreset mode and sums rewards itself.
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    envs = RecordEpisodeStatistics(make(world, reward="depth"))
    envs.reset(seed=1)
    checked = 0
    for _ in range(120):
        _, _, _, _, info = envs.step(envs.action_space.sample())
        if "episode" in info:
            ended = info["_episode"]
            np.testing.assert_array_equal(ended, info["_final_info"])
            np.testing.assert_allclose(
                info["episode"]["r"][ended], info["final_info"]["return"][ended], rtol=1e-4,
                atol=1e-4,
            )
            np.testing.assert_array_equal(
                info["episode"]["l"][ended], info["final_info"]["length"][ended]
            )
            checked += ended.sum()
    assert checked > 10
    envs.close()


def test_an_episode_file_is_played_in_order_and_round_again(world, episode_file):
    import json

    with open(episode_file) as f:
        count = len(json.load(f)["episodes"])
    envs = objnav.make_vec(episodes=episode_file, num_envs=3, resolution=world["resolution"],
                           prepared_dir=world["prepared_dir"], verbose=False)
    assert sorted(envs.scenes) == sorted(world["scenes"]), "the scenes come from the file"
    _, info = envs.reset(seed=0)
    assert list(info["episode_id"]) == [0, 1, 2]
    seen = set(info["episode_id"])
    for _ in range(400):
        _, _, _, _, info = envs.step(np.full(3, DONE))
        seen.update(info["episode_id"])
    # Done at once ends every episode in one step: the list is played round and round.
    assert max(seen) > count
    assert envs.describe(0)["max_steps"] in (100, 200), "episode files use the evaluation limits"
