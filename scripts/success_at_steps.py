#!/usr/bin/env python3
"""Success rate of training episodes against environment steps, mean ± std over runs.

Reads each run folder's train.jsonl (objnav's training log), interpolates its windowed
success rate at the given environment steps, and prints one Markdown row per group:

    python3 scripts/success_at_steps.py --steps 10000,20000 LABEL='runs/x/*seed=*' ...

A cell is "–" when a run of the group ended before that step. Python 3 standard library only.
"""
import argparse
import glob
import json
import statistics
import sys


def success_at(log, step):
    prev = None
    for row in log:
        if row["frames"] >= step:
            if prev is None:
                return row["success"]
            a = (step - prev["frames"]) / (row["frames"] - prev["frames"])
            return prev["success"] + a * (row["success"] - prev["success"])
        prev = row
    return None


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", required=True, help="comma-separated environment steps")
    p.add_argument("groups", nargs="+", help="LABEL=GLOB of run folders")
    args = p.parse_args()
    steps = [int(s) for s in args.steps.split(",")]
    print("| runs | n | " + " | ".join(f"{s:,}" for s in steps) + " |")
    print("|---" * (len(steps) + 2) + "|")
    for group in args.groups:
        label, _, pattern = group.partition("=")
        runs = sorted(glob.glob(pattern))
        if not runs:
            sys.exit(f"{label}: no run folder matches {pattern}")
        logs = []
        for run in runs:
            with open(f"{run}/train.jsonl") as f:
                logs.append([json.loads(line) for line in f if line.strip()])
        cells = []
        for s in steps:
            values = [success_at(log, s) for log in logs]
            if any(v is None for v in values):
                cells.append("–")
            elif len(values) > 1:
                m, sd = statistics.mean(values), statistics.stdev(values)
                cells.append(f"{100 * m:.1f} ± {100 * sd:.1f}")
            else:
                cells.append(f"{100 * values[0]:.1f}")
        print(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
