#!/usr/bin/env python3
"""Runs every shipped scene (simulate, steady) and plan, and a small ensemble of
line-turn-robust.json, and the studies (reduced on a scene and on a problem, a small sweep and a
small accuracy grid), with two towcable binaries, and compares their files byte for byte,
wall times and real-time factors masked (the studies' tables and pictures, which
print wall times, are left out: their CSV and JSON are compared). Prints each file that differs and a count.

    python3 scripts/compare_outputs.py OLD_BINARY NEW_BINARY [--skip NAME ...]

speed-change-plan.json (about 12 minutes) is skipped unless asked for with --all.
"""
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WALL = re.compile(r'"([a-z_]*wall_time_s|solve_time_s|planning_time_s|real_time_factor)": *[-0-9.eE+]+')
STDOUT_TIMES = re.compile(r"in [0-9.]+ s|[0-9.]+ s of planning|\[[0-9.]+ s\]")


def run_all(binary, out):
    skip = set() if "--all" in sys.argv else {"speed-change-plan"}
    for f in sorted(os.listdir(os.path.join(ROOT, "problems"))):
        if not f.endswith(".json"):
            continue
        name, path = f[:-5], os.path.join(ROOT, "problems", f)
        if name in skip:
            continue
        doc = json.load(open(path))
        kind = ["survey"] if "lines" in doc else ["plan"] if "goal" in doc else ["simulate", "steady"]
        for k in kind:
            d = os.path.join(out, f"{name}-{k}")
            r = subprocess.run([binary, "-q", k, path, "--out", d], capture_output=True, text=True)
            open(d + ".stdout", "w").write(r.stdout + r.stderr)
    studies = [
        ["study", "reduced", os.path.join(ROOT, "problems", "u-turn.json")],
        ["study", "reduced", os.path.join(ROOT, "problems", "line-turn-on-line.json")],
        ["study", "sweep", os.path.join(ROOT, "problems", "u-turn.json"), "--speeds", "2,3", "--rates", "0.3"],
        ["study", "accuracy", os.path.join(ROOT, "problems", "u-turn.json"), "--segments", "10,20",
         "--time-steps", "2,4", "--effects", "reduced,bending", "--position-tols", "0.1"],
    ]
    for k, args in enumerate(studies):
        d = os.path.join(out, f"study-{k}-{args[1]}")
        r = subprocess.run([binary, "-q", *args, "--out", d], capture_output=True, text=True)
        open(d + ".stdout", "w").write(r.stdout + r.stderr)
    plan = os.path.join(out, "line-turn-robust-plan")
    subprocess.run([binary, "-q", "ensemble", os.path.join(ROOT, "problems", "line-turn-robust.json"),
                    "--plan", plan, "--runs", "12", "--out", os.path.join(out, "ens")], capture_output=True)


def normalised(path, base):
    text = open(path, errors="replace").read().replace(base, "DIR")
    text = WALL.sub("W", text)
    if path.endswith(".csv"):
        # Wall-time columns (solve_time_s, wall_time_s, reduced_wall_time_s, ...) are masked.
        rows = [l.split(",") for l in text.split("\n")]
        timed = [k for k, h in enumerate(rows[0]) if "time_s" in h and "wall" in h or h == "solve_time_s"]
        text = "\n".join(",".join("W" if k in timed else c for k, c in enumerate(r)) for r in rows)
    if path.endswith(".stdout"):
        text = STDOUT_TIMES.sub("T", text)
    return text


def timed_only(path):
    """A study's tables and pictures print wall times (masked in its CSV and JSON)."""
    return "/study-" in path and path.endswith((".md", ".svg"))


def main():
    old, new = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        run_all(old, a)
        run_all(new, b)
        n, differ = 0, 0
        for root, _, files in os.walk(a):
            for f in files:
                pa = os.path.join(root, f)
                pb = os.path.join(b, os.path.relpath(pa, a))
                if timed_only(pa):
                    continue
                n += 1
                if not os.path.exists(pb) or normalised(pa, a) != normalised(pb, b):
                    differ += 1
                    print("differs:", os.path.relpath(pa, a))
        print(f"{n} files compared, {differ} differ")
        sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
