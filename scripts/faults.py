#!/usr/bin/env python3
"""Fault trials against objnav's run folders (docs/RELIABILITY.md, "Fault trials").

    python3 scripts/faults.py [--trials N] [--seed S] [--binary PATH]   # or: just faults N

Each trial trains configs/quick.toml (A3C compact, one bathroom, 8 lockstep environments)
with a checkpoint every CKPT episodes and kills it with SIGKILL at a random moment (often
inside a checkpoint or log write, which come every few milliseconds), then resumes it to the
end and checks the run folder: the resume works, the episodes lost per kill are at most one
checkpoint interval (plus one lockstep batch), and the log has no duplicated or cut lines.
Then, once each: a full disk (a small tmpfs) as --out and as the prepared cache, a read-only
run folder (a tmpfs remounted read-only) for eval and --resume, and two processes on one run
folder. The tmpfs trials need root (mount); without it they are reported as skipped.

It prints a table and exits non-zero when any check fails. It takes about a minute per ten
trials on two cores, so it is not part of .ci/run.
"""

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "quick.toml"
EPISODES = 6000
CKPT = 500
LOG = 100
BATCH = 8  # environments per worker: a lockstep batch may overshoot a mark by this much


def train_args(binary, out, prepared, *extra):
    return [
        str(binary), "train", "--config", str(CONFIG), "--prepared", str(prepared),
        "--episodes", str(EPISODES), "--workers", "1", "--checkpoint-every", str(CKPT),
        "--log-every", str(LOG), "--out", str(out), "--quiet", *extra,
    ]


# Errors as users see them, without Rust's backtraces.
ENV = {**os.environ, "RUST_BACKTRACE": "0"}


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, env=ENV, **kw)


def latest_episodes(out):
    """The episodes of the checkpoint `latest.json` names (0 when none)."""
    try:
        latest = json.loads((out / "checkpoints" / "latest.json").read_text())
        state = json.loads((out / "checkpoints" / latest["dir"] / "state.json").read_text())
        return state["episodes"]
    except (OSError, ValueError, KeyError):
        return 0


def log_lines(out):
    """(episode counts of the lines that parse, lines that do not)."""
    try:
        text = (out / "train.jsonl").read_text()
    except OSError:
        return [], 0
    counts, cut = [], 0
    for line in text.splitlines():
        try:
            counts.append(json.loads(line)["episodes"])
        except (ValueError, KeyError):
            cut += 1
    return counts, cut


def kill_trial(binary, work, prepared, rng, i):
    """Start, kill -9 at a random moment, resume to the end; what happened."""
    out = work / f"kill-{i}"
    p = subprocess.Popen(train_args(binary, out, prepared), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    time.sleep(rng.uniform(0.3, 3.0))
    finished_first = p.poll() is not None
    p.send_signal(signal.SIGKILL)
    p.wait()
    logged, _ = log_lines(out)
    reached = max(logged, default=0)
    kept = latest_episodes(out)
    if kept == 0:
        # Killed before the first checkpoint: the run starts over (what a sweep does).
        r = run(train_args(binary, out, prepared, "--overwrite"))
    else:
        r = run([str(binary), "train", "--resume", "--out", str(out), "--quiet"])
    counts, cut = log_lines(out)
    return {
        "resumed": r.returncode == 0,
        "error": r.stderr.strip().splitlines()[-1] if r.returncode else "",
        "finished_before_kill": finished_first,
        "lost": max(reached - kept, 0),
        "duplicated": len(counts) - len(set(counts)),
        "cut": cut,
        "ordered": counts == sorted(counts),
        "complete": bool(counts) and counts[-1] >= EPISODES,
    }


def mount_tmpfs(path, size):
    path.mkdir(parents=True, exist_ok=True)
    r = run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)])
    return r.returncode == 0


def umount(path):
    run(["umount", "-l", str(path)])


def full_disk_trials(binary, work, prepared):
    """--out and --prepared on a 1 MiB tmpfs: a clear error naming a file, no panic."""
    results = []
    disk = work / "full"
    if not mount_tmpfs(disk, "1m"):
        return [("full disk as --out", None, "skipped: mount needs root"),
                ("full disk as prepared cache", None, "skipped: mount needs root")]
    try:
        # Fill the disk but for a few KiB, so the first checkpoint cannot fit.
        (disk / "ballast").write_bytes(b"\0" * (1024 * 1024 - 64 * 1024))
        r = run(train_args(binary, disk / "run", prepared))
        ok = r.returncode != 0 and "panicked" not in r.stderr and "No space" in r.stderr
        results.append(("full disk as --out", ok, last_line(r.stderr)))
        r = run(train_args(binary, work / "full-cache-run", disk / "prepared"))
        ok = r.returncode != 0 and "panicked" not in r.stderr and "No space" in r.stderr
        left = [p.name for p in (disk / "prepared").glob("*")] if (disk / "prepared").exists() else []
        ok = ok and not any(".tmp" in n for n in left)
        results.append(("full disk as prepared cache", ok, last_line(r.stderr)))
        # Pictures onto the full disk: an error, and no empty or partial PNG left.
        for name, args in [
            ("full disk: render", ["render", "FloorPlan1", "--pose=1.0,1.5,225,30",
                                   "--resolution", "300", "--out", str(disk / "render")]),
            ("full disk: scene show", ["scene", "show", "FloorPlan201", "--png",
                                       str(disk / "map.png")]),
        ]:
            for p in disk.iterdir():
                shutil.rmtree(p) if p.is_dir() else p.unlink()
            (disk / "ballast").write_bytes(b"\0" * (1024 * 1024 - 8 * 1024))
            r = run([str(binary), *args])
            pngs = list(disk.rglob("*.png")) + [p for p in disk.rglob("*") if ".tmp" in p.name]
            ok = r.returncode != 0 and "panicked" not in r.stderr and not pngs
            said = last_line(r.stderr) + (f" (left: {[p.name for p in pngs]})" if pngs else "")
            results.append((name, ok, said))
    finally:
        umount(disk)
    return results


def read_only_trial(binary, work, prepared):
    """A finished run on a tmpfs remounted read-only: eval prints and names the unwritten
    file; --resume refuses with an error, no panic."""
    ro = work / "ro"
    if not mount_tmpfs(ro, "64m"):
        return [("read-only run folder", None, "skipped: mount needs root")]
    try:
        r = run(train_args(binary, ro / "run", prepared))
        if r.returncode != 0:
            return [("read-only run folder", False, "could not train: " + last_line(r.stderr))]
        run(["mount", "-o", "remount,ro", str(ro)])
        e = run([str(binary), "eval", str(ro / "run"), "--per-room", "20", "--quiet"])
        ok_eval = e.returncode != 0 and "SR %" in e.stdout and "could not be written" in e.stderr
        s = run([str(binary), "train", "--resume", "--episodes", str(EPISODES + 500),
                 "--out", str(ro / "run"), "--quiet"])
        ok_resume = s.returncode != 0 and "panicked" not in s.stderr
        return [("read-only run folder: eval", ok_eval, last_line(e.stderr)),
                ("read-only run folder: --resume", ok_resume, last_line(s.stderr))]
    finally:
        umount(ro)


def two_owner_trial(binary, work, prepared):
    """A second train on a folder being trained is refused; the first finishes unharmed."""
    out = work / "shared"
    first = subprocess.Popen(train_args(binary, out, prepared), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, env=ENV)
    deadline = time.time() + 30
    while not (out / ".lock").exists() and time.time() < deadline:
        time.sleep(0.05)
    second = run(train_args(binary, out, prepared, "--overwrite"))
    _, err = first.communicate()
    counts, cut = log_lines(out)
    ok = (second.returncode != 0 and "in use by another objnav session" in second.stderr
          and first.returncode == 0 and counts and counts[-1] >= EPISODES and cut == 0)
    return [("two processes on one run folder", ok, last_line(second.stderr))]


WORK = None  # the trials' temporary folder, shown as WORK in messages


def last_line(text):
    """The error line of objnav's message (its last cause), shortened."""
    if WORK:
        text = text.replace(str(WORK), "WORK")
    lines = [l.strip() for l in text.strip().splitlines()
             if l.strip() and not l.startswith("objnav: using")]
    lines = [l.split(": ", 1)[1] if l[:1].isdigit() and ": " in l else l
             for l in lines if l != "Caused by:" and not l.startswith("trial ")]
    said = ": ".join(lines[-2:]) if len(lines) > 1 else "".join(lines)
    return said[:200]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--binary", type=Path, default=ROOT / "target" / "release" / "objnav")
    args = ap.parse_args()
    if not args.binary.exists():
        sys.exit(f"{args.binary}: no objnav binary (cargo build --release -p objnav)")
    rng = random.Random(args.seed)
    global WORK
    work = Path(tempfile.mkdtemp(prefix="objnav-faults-"))
    WORK = work
    prepared = work / "prepared"
    try:
        warm = run(train_args(args.binary, work / "warm", prepared))
        if warm.returncode != 0:
            sys.exit("the warm-up run failed: " + warm.stderr)
        kills = []
        for i in range(args.trials):
            t = kill_trial(args.binary, work, prepared, rng, i)
            kills.append(t)
            print(f"trial {i + 1}/{args.trials}: lost {t['lost']} episodes, "
                  f"{'resumed' if t['resumed'] else 'FAILED ' + t['error']}", file=sys.stderr)
        others = (full_disk_trials(args.binary, work, prepared)
                  + read_only_trial(args.binary, work, prepared)
                  + two_owner_trial(args.binary, work, prepared))
    finally:
        shutil.rmtree(work, ignore_errors=True)

    bound = CKPT + BATCH
    resumed = sum(t["resumed"] and t["complete"] and t["ordered"] for t in kills)
    lost = [t["lost"] for t in kills]
    dup = sum(t["duplicated"] for t in kills)
    cut = sum(t["cut"] for t in kills)
    print(f"| kill -9 trials | resumed to the end | episodes lost per kill (max; bound {bound}) "
          f"| mean lost | duplicated log lines | cut log lines |")
    print("| --- | --- | --- | --- | --- | --- |")
    print(f"| {len(kills)} | {resumed} | {max(lost, default=0)} | "
          f"{sum(lost) / max(len(lost), 1):.0f} | {dup} | {cut} |")
    print()
    print("| fault | result | what objnav said |")
    print("| --- | --- | --- |")
    failed = resumed != len(kills) or max(lost, default=0) > bound or dup or cut
    for name, ok, said in others:
        verdict = "skipped" if ok is None else ("as promised" if ok else "FAILED")
        failed = failed or ok is False
        print(f"| {name} | {verdict} | {said.replace('|', '/')} |")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
