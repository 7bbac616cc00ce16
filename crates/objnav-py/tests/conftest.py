"""Shared fixtures: a small world (two scenes at 64 px, prepared once per session into a
temporary folder) so the suite runs in seconds."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import objnav

# A kitchen and a bathroom of the paper split's test part (both rooms of the CLI's CI checks).
SCENES = ["FloorPlan25", "FloorPlan425"]
RESOLUTION = 64


@pytest.fixture(scope="session")
def prepared(tmp_path_factory):
    return str(tmp_path_factory.mktemp("prepared"))


@pytest.fixture(scope="session")
def world(prepared):
    """Keyword arguments of make_vec / evaluate for the small world."""
    return {"scenes": SCENES, "resolution": RESOLUTION, "prepared_dir": prepared}


def objnav_bin():
    """The objnav binary of this checkout (OBJNAV_BIN, else target/release/objnav), or None."""
    named = os.environ.get("OBJNAV_BIN")
    if named:
        if not Path(named).is_file():
            raise FileNotFoundError(f"OBJNAV_BIN={named} does not exist")
        return named
    root = Path(__file__).resolve().parents[3]
    built = root / "target" / "release" / "objnav"
    return str(built) if built.is_file() else shutil.which("objnav")


@pytest.fixture(scope="session")
def episode_file(tmp_path_factory, prepared):
    """An episode file of the test part's two scenes, written by objnav's own generator."""
    path = tmp_path_factory.mktemp("episodes") / "episodes.json"
    binary = objnav_bin()
    if binary is None:
        if os.environ.get("CI"):
            raise FileNotFoundError("CI needs the objnav binary: set OBJNAV_BIN")
        pytest.skip("no objnav binary (build it with cargo build --release -p objnav)")
    subprocess.run(
        [binary, "episodes", "--part", "test", "--scenes", *SCENES, "--per-room", "15",
         "--resolution", str(RESOLUTION), "--prepared", prepared, "--out", str(path)],
        check=True,
        capture_output=True,
    )
    return str(path)
