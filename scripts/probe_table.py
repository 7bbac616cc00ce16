#!/usr/bin/env python3
"""Training and test figures of groups of runs (run folders or their records), mean ± std.

For each group (LABEL=GLOB of run folders, or several globs separated by spaces), one
Markdown row: the training success rate of
the log window ending at each of the given episode counts (train.jsonl), the mean episode
length and partial reward per episode (the `partial_target` + `partial_parents` terms) of
the last window, and the test SR and SPL of selection.json (L >= 1):

    python3 scripts/probe_table.py --episodes 25000,50000,100000 LABEL='results/x/*' ...

The std is the sample std over the group's runs; a group of one run shows its value. A cell is
"–" when a run of the group has no log window at that count. Python 3 standard library only.
"""
import argparse
import glob
import json
import os
import statistics
import sys


def at(log, episodes):
    """The log line whose window ends at `episodes` (the first at or beyond it)."""
    for row in log:
        if row["episodes"] >= episodes:
            return row
    return None


def cell(values, scale=100.0, digits=1):
    if any(v is None for v in values):
        return "–"
    if len(values) > 1:
        m, sd = statistics.mean(values), statistics.stdev(values)
        return f"{scale * m:.{digits}f} ± {scale * sd:.{digits}f}"
    return f"{scale * values[0]:.{digits}f}"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", required=True, help="comma-separated training episodes")
    p.add_argument("groups", nargs="+", help="LABEL=GLOB [GLOB ...] of run folders")
    args = p.parse_args()
    marks = [int(s) for s in args.episodes.split(",")]
    head = [f"train SR at {m // 1000}k" for m in marks]
    head += ["length (last window)", "partial reward / episode", "test SR", "test SPL"]
    print("| runs | n | " + " | ".join(head) + " |")
    print("|---" * (len(head) + 2) + "|")
    for group in args.groups:
        label, _, pattern = group.partition("=")
        # Several globs, separated by spaces, make one group (seeds kept in two sweeps).
        found = {r for pat in pattern.split() for r in glob.glob(pat)}
        runs = sorted(r for r in found if os.path.isfile(f"{r}/train.jsonl"))
        if not runs:
            sys.exit(f"{label}: no run folder matches {pattern}")
        logs, tests = [], []
        for run in runs:
            with open(f"{run}/train.jsonl") as f:
                logs.append([json.loads(line) for line in f if line.strip()])
            try:
                with open(f"{run}/selection.json") as f:
                    tests.append(json.load(f)["test"]["summary"]["all"])
            except FileNotFoundError:
                tests.append(None)
        cells = []
        for m in marks:
            rows = [at(log, m) for log in logs]
            cells.append(cell([r and r["success"] for r in rows]))
        last = [log[-1] if log else None for log in logs]
        cells.append(cell([r and r["length"] for r in last], 1.0))
        cells.append(
            cell(
                [r and r["terms"]["partial_target"] + r["terms"]["partial_parents"] for r in last],
                1.0,
                2,
            )
        )
        cells.append(cell([t and t["success"] for t in tests]))
        cells.append(cell([t and t["spl"] for t in tests]))
        print(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
