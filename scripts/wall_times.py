#!/usr/bin/env python3
"""Training wall time of recorded runs, per cell of a sweep, from their `train.jsonl` logs.

    python3 scripts/wall_times.py results/compact-text results/compact-reference

Each log line's `elapsed_s` counts from the start of its session and restarts at 0 when a run
is resumed, so a run's training time is the sum, over its sessions, of the last `elapsed_s`
before each restart (a killed session counts up to its last logged line; evaluation is not
included). One Markdown row per cell (the run folder's name without `train.seed`): the runs,
the fewest and most seconds, and how many of them were resumed; then the total in hours.
Python 3 standard library only.
"""
import glob
import json
import os
import re
import sys


def wall(log_path):
    """(seconds of training, sessions) of one run's `train.jsonl`."""
    total, last, sessions = 0.0, 0.0, 1
    with open(log_path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                elapsed = float(json.loads(line)["elapsed_s"])
            except (ValueError, KeyError, TypeError) as e:
                sys.exit(f"{log_path}:{number}: no readable elapsed_s ({e})")
            if elapsed < last:
                total += last
                sessions += 1
            last = elapsed
    return total + last, sessions


def main(roots):
    if not roots:
        sys.exit(__doc__.strip())
    rows, grand, count = [], 0.0, 0
    for root in roots:
        logs = sorted(glob.glob(os.path.join(root, "*", "train.jsonl")))
        if not logs:
            sys.exit(f"{root}: no run records (RUN/train.jsonl) found")
        cells = {}
        for log in logs:
            name = os.path.basename(os.path.dirname(log))
            cell = re.sub(r"train\.seed=[^,]*", "", name).replace(",,", ",").strip(",") or name
            cells.setdefault(cell, []).append(wall(log))
        for cell, runs in cells.items():
            seconds = [s for s, _ in runs]
            resumed = sum(1 for _, n in runs if n > 1)
            grand += sum(seconds)
            count += len(runs)
            rows.append(
                f"| {os.path.basename(os.path.normpath(root))} | {cell} | {len(runs)} "
                f"| {min(seconds):,.0f} – {max(seconds):,.0f} | {resumed} |"
            )
    print("| sweep | cell | runs | seconds (fewest – most) | resumed |")
    print("| --- | --- | ---: | ---: | ---: |")
    print("\n".join(rows))
    print(f"\n{count} runs, {grand / 3600:.1f} hours of training in all.")


if __name__ == "__main__":
    main(sys.argv[1:])
