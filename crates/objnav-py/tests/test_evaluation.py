"""The evaluation protocol from Python against nav-env's own loop and objnav's command line."""

import json
import subprocess

import numpy as np
import pytest

import objnav
from conftest import RESOLUTION, objnav_bin


def test_random_policy_matches_the_native_evaluation(world):
    kw = {k: world[k] for k in ("scenes", "resolution", "prepared_dir")}
    py = objnav.evaluate(objnav.RandomPolicy(1), per_room=20, episode_seed=10, **kw)
    native = json.loads(
        objnav._objnav.native_baseline("random", seed=1, generate=(20, 10), **kw)
    )
    assert py["all"] == native["all"] and py["long"] == native["long"]
    assert py["per_room"] == native["per_room"]
    assert py["all"]["episodes"] == 40
    assert 0.0 <= py["all"]["success"] < 0.5
    # Another seed, another stream.
    other = objnav.evaluate(objnav.RandomPolicy(2), per_room=20, episode_seed=10, **kw)
    assert other["results"] != py["results"]


def test_random_policy_matches_objnav_eval(world, episode_file):
    py = objnav.evaluate(
        objnav.RandomPolicy(1), episodes=episode_file, resolution=RESOLUTION,
        prepared_dir=world["prepared_dir"],
    )
    out = subprocess.run(
        [objnav_bin(), "eval", "--policy", "random", "--seed", "1", "--episodes", episode_file,
         "--resolution", str(RESOLUTION), "--prepared", world["prepared_dir"], "--quiet",
         "--json"],
        check=True, capture_output=True, text=True,
    )
    cli = json.loads(out.stdout)["summaries"][0]
    assert py["all"] == cli["all"] and py["long"] == cli["long"]
    assert py["all"]["episodes"] == 30


def test_the_oracle_is_perfect(world, episode_file):
    s = objnav.evaluate(
        objnav.OraclePolicy(), episodes=episode_file, resolution=RESOLUTION,
        prepared_dir=world["prepared_dir"],
    )
    assert s["all"]["success"] == 1.0 and s["all"]["spl"] == 1.0
    assert s["long"]["episodes"] > 0 and s["long"]["success"] == 1.0
    assert all(r["success"] and r["length"] == r["optimal"] for r in s["results"])


def test_a_python_policy_is_called_with_starts(world):
    calls = []

    def policy(obs, starts):
        calls.append(starts.copy())
        return np.full(len(starts), objnav.ACTIONS.index("Done"))

    s = objnav.evaluate(policy, per_room=5, num_envs=4, **world)
    # Done at once: every episode lasts one action and fails unless the target is in view.
    assert all(r["length"] == 1 for r in s["results"])
    assert calls[0].all()
    assert s["all"]["episodes"] == 10
    assert s["all"]["success"] < 1.0


def test_policy_errors_propagate(world):
    def broken(obs, starts):
        raise KeyError("no such head")

    with pytest.raises(KeyError, match="no such head"):
        objnav.evaluate(broken, per_room=2, **world)


def test_verbose_evaluation_reports_progress(world, capsys):
    s = objnav.evaluate(objnav.RandomPolicy(3), per_room=5, verbose=True, **world)
    err = capsys.readouterr().err
    assert "evaluated 10 of 10 episodes" in err
    assert s["all"]["episodes"] == 10
