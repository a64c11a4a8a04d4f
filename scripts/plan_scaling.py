#!/usr/bin/env python3
"""How the planner's time grows with the planning grid: line-turn.json planned on several
(segments x steps) grids, one round, checked on 4x the segments. Prints a Markdown table.

    cargo build --release && python3 scripts/plan_scaling.py
"""
import csv
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("TOWCABLE_BIN", os.path.join(ROOT, "target", "release", "towcable"))
GRIDS = [(10, 30), (13, 40), (20, 40), (13, 80), (20, 60), (30, 100), (40, 100)]

def main():
    base = json.load(open(os.path.join(ROOT, "problems", "line-turn.json")))
    base["scene"] = os.path.join(ROOT, "problems", base["scene"])
    print("| segments x steps | decision variables | SCP iterations | largest subproblem (variables) | mean subproblem (s) | all subproblems (s) | plan and check (s) | maneuver (s) | verified |")
    print("|---|---|---|---|---|---|---|---|---|")
    for seg, steps in GRIDS:
        p = json.loads(json.dumps(base))
        p["planning"] = {"segments": seg, "steps": steps}
        p["verification"] = {"segments": 4 * seg, "rounds": 1, "margin_m": 1.0}
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "p.json")
            json.dump(p, open(path, "w"))
            out = os.path.join(d, "out")
            subprocess.run([BIN, "plan", path, "--quiet", "--out", out], capture_output=True, text=True)
            plan = json.load(open(os.path.join(out, "plan.json")))
            ver = json.load(open(os.path.join(out, "verification.json")))
            rows = list(csv.DictReader(open(os.path.join(out, "iterations.csv"))))
            solve = sum(float(x["solve_time_s"]) for x in rows)
            print(f"| {seg} x {steps} | {1 + 2 * steps} | {len(rows)} | {max(int(x['variables']) for x in rows)} | "
                  f"{solve / max(len(rows), 1):.3f} | {solve:.1f} | {plan['wall_time_s']:.1f} | {plan['time_s']:.1f} | "
                  f"{'yes' if ver['passed'] else 'no'} |")
            sys.stdout.flush()

if __name__ == "__main__":
    main()
