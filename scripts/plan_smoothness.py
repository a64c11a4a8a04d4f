#!/usr/bin/env python3
"""Maneuver time, smoothness and verification of plan directories written by `towcable plan`.

    python3 scripts/plan_smoothness.py out/line-turn out/line-turn-tight ...

Works on plans written before the turn rate became continuous (per-step rates in `controls`)
and after (knot rates in `vessel`), so old and new plans compare with one rule: sign changes
of the turn rate ignoring |rate| < 0.02 deg/s, and its total variation over its peak.
"""
import json
import sys


def rates(plan):
    v = plan["vessel"]
    if "turn_rate_deg_s" in v[0]:
        return [s["turn_rate_deg_s"] for s in v]
    return [c["turn_rate_deg_s"] for c in plan["controls"]]


def smoothness(r):
    peak = max(abs(x) for x in r)
    tv = sum(abs(b - a) for a, b in zip(r, r[1:]))
    # A piecewise-constant rate jumps from 0 at the start and back to 0 at the end too.
    if "old" in globals() and old:
        tv += abs(r[0]) + abs(r[-1])
    signs = [1 if x > 0 else -1 for x in r if abs(x) >= 0.02]
    changes = sum(1 for a, b in zip(signs, signs[1:]) if a != b)
    return changes, tv / peak if peak > 0 else 0.0, peak


print("| plan | time (s) | sign changes | variation / peak | peak rate (deg/s) | verified | wall (s) |")
print("|---|---|---|---|---|---|---|")
for d in sys.argv[1:]:
    plan = json.load(open(f"{d}/plan.json"))
    check = json.load(open(f"{d}/verification.json"))
    old = "turn_rate_deg_s" not in plan["vessel"][0]
    ch, tv, peak = smoothness(rates(plan))
    verified = plan.get("verified", check["passed"] and plan["feasible"])
    print(f"| {d} | {plan['time_s']:.1f} | {ch} | {tv:.1f} | {peak:.3f} | {verified} | {plan['wall_time_s']:.1f} |")
