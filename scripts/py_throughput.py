#!/usr/bin/env python3
"""Environment steps per second of objnav's Python vector environment (docs/PERFORMANCE.md,
"Python"): N = 1, 8, 64 environments over the paper split's 80 training scenes, a uniform
random policy, full observations. Three figures per N from one process: the Rust loop alone
(`time_native`, no Python), Python with the observations handed out as the arrays Rust writes
into (`copy=False`), and Python with fresh copies every step (`copy=True`, the default).

    python scripts/py_throughput.py [--steps-per-n 200000] [--prepared DIR]

Needs the package installed (crates/objnav-py/README.md).
"""

import argparse
import os
import tempfile
import time

import numpy as np

import objnav


def python_rate(envs, total):
    rng = np.random.default_rng(0)
    n = envs.num_envs
    steps = max(1, total // n)
    actions = rng.integers(0, 6, size=(steps, n))
    envs.reset(seed=1)
    t0 = time.perf_counter()
    for a in actions:
        envs.step(a)
    return steps * n / (time.perf_counter() - t0)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps-per-n", type=int, default=200_000,
                   help="environment steps per measurement (default 200,000)")
    p.add_argument("--prepared", default=os.path.join(tempfile.gettempdir(), "objnav-py-prepared"))
    p.add_argument("--resolution", type=int, default=64,
                   help="rendering the observations are prepared from (does not change their size)")
    args = p.parse_args()
    print(f"objnav Python throughput: paper train part, random actions, "
          f"{args.steps_per_n:,} environment steps per figure")
    print(f"{'N':>4} {'Rust loop':>14} {'Python, no copy':>16} {'Python, copy':>14} "
          f"{'obs bytes/env':>14}")
    for n in (1, 8, 64):
        common = dict(part="train", num_envs=n, reward="depth", seed=1,
                      resolution=args.resolution, prepared_dir=args.prepared, verbose=False)
        fast = objnav.make_vec(copy=False, **common)
        obs, _ = fast.reset(seed=1)
        size = sum(v[0].nbytes for v in obs.values())
        steps = max(1, args.steps_per_n // n)
        native = steps * n / fast._core.time_native(steps, 1)
        no_copy = python_rate(fast, args.steps_per_n)
        copy = python_rate(objnav.make_vec(copy=True, **common), args.steps_per_n)
        print(f"{n:>4} {native:>12,.0f}/s {no_copy:>14,.0f}/s {copy:>12,.0f}/s {size:>14,}")


if __name__ == "__main__":
    main()
