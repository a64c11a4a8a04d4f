#!/usr/bin/env python3
"""Runs the reference tow in MoorDyn (explicit lumped mass) beside towcable and prints a table.

Not part of the tests. Installs MoorDyn from PyPI into a local virtual environment on first use:

    python3 scripts/peer_moordyn.py            # straight tow and u-turn, 100 segments
    MOORDYN_DT=5e-4 SEGMENTS=200 python3 scripts/peer_moordyn.py   # other step, finer grid

The cable's weights in water are set to what MoorDyn derives from mass and diameter.

It builds u-turn.json's cable in MoorDyn (tension only, EI = 0, the same drag and added-mass
coefficients, a drogue point), spins it up from rest to the steady 3 m/s tow, then drives the
fairlead along the same 900 s u-turn, and compares the drogue depth and the fairlead tension
with `towcable simulate problems/u-turn.json` (reduced model, 100 segments, dt 0.5 s).

    python3 scripts/peer_moordyn.py --plan PROBLEM PLANDIR    # a plan flown in MoorDyn

flies a plan (`towcable plan PROBLEM --out PLANDIR`: its helm.csv, the vessel's track at most
5 s apart) in MoorDyn on the check's grid, from the steady tow at the start speed, and prints
the constrained section's depth range against the problem's band beside the plan's own check:
an independent simulator's word on the plan.
"""
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(ROOT, "target", "peer-venv")


def ensure_moordyn():
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "moordyn==2.7.2", "numpy"])
    if os.path.realpath(sys.prefix) != os.path.realpath(VENV):
        os.execv(py, [py] + sys.argv)


def vessel(t, legs, speed0):
    """Tow-point position and velocity for hold/turn legs at constant speed (compass heading)."""
    x = y = 0.0
    h = 0.0
    v = speed0
    t0 = 0.0
    for kind, dur, rate in legs + [("hold", math.inf, 0.0)]:
        tau = min(t - t0, dur)
        if kind == "hold":
            x += v * math.sin(h) * tau
            y += v * math.cos(h) * tau
        else:
            w = math.radians(rate)
            h1 = h + w * tau
            x += v / w * (math.cos(h) - math.cos(h1))
            y += v / w * (math.sin(h1) - math.sin(h))
            h = h1
        if t - t0 <= dur:
            return (x, y, 0.0), (v * math.sin(h), v * math.cos(h), 0.0)
        t0 += dur
    raise AssertionError


def moordyn_file(path, scene, segs, dtm, y0):
    tow, arr = scene["cable"]["sections"]
    rho = scene["water"]["density_kg_m3"]
    drogue = scene["tail"]["drogue"]
    m_pt = 1.0  # a small mass for the drogue point, made neutral by its volume
    total = tow["length_m"] + arr["length_m"]
    n_tow = round(segs * tow["length_m"] / total)
    n_arr = segs - n_tow
    with open(path, "w") as f:
        f.write("--------------------- MoorDyn Input File ------------------------------------\n")
        f.write("towcable reference tow\n")
        f.write("---------------------- LINE TYPES -----------------------------------------------------\n")
        f.write("TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx\n(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)\n")
        for name, s in (("tow", tow), ("array", arr)):
            f.write(f"{name} {s['diameter_m']} {s['mass_kg_m']} {s['ea_n']} -0.8 0 {s['cn']} {s['ca']} {s['ct']} 0\n")
        f.write("---------------------- POINTS ---------------------------------------------------------\n")
        f.write("ID Attachment X Y Z Mass Volume CdA Ca\n(#) (-) (m) (m) (m) (kg) (m^3) (m^2) (-)\n")
        f.write(f"1 Coupled 0 {y0} 0 0 0 0 0\n")
        f.write(f"2 Free 0 {y0 - tow['length_m'] * 0.7} {-tow['length_m'] * 0.7} 0 0 0 0\n")
        f.write(f"3 Free 0 {y0 - tow['length_m'] * 0.7 - arr['length_m'] * 0.99} {-tow['length_m'] * 0.7} {m_pt} {m_pt / rho} {drogue['drag_area_m2']} 0\n")
        f.write("---------------------- LINES ----------------------------------------------------------\n")
        f.write("ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs\n(#) (name) (#) (#) (m) (-) (-)\n")
        f.write(f"1 tow 2 1 {tow['length_m']} {n_tow} -\n")
        f.write(f"2 array 3 2 {arr['length_m']} {n_arr} -\n")
        f.write("---------------------- OPTIONS --------------------------------------------------------\n")
        f.write(f"{dtm} dtM\n5000 WtrDpth\n{rho} rho\n9.81 g\n0 writeLog\n1 disableOutput\n1 disableOutTime\n")
        f.write("------------------------- need this line ----------------------------------------------\n")


def read_columns(path, names):
    """Rows of the named columns of a CSV file, as tuples of floats."""
    with open(path) as f:
        head = f.readline().strip().split(",")
        idx = [head.index(n) for n in names]
        return [tuple(float(c[i]) for i in idx) for c in (line.split(",") for line in f)]


def spin_up(system, speed, y0, spinup, dt_out):
    """A smooth ramp from rest to the tow speed along +y, then straight until steady; returns
    the fairlead's y at the end, the time reached and the last fairlead force."""
    import moordyn

    ramp = spinup / 3.0
    t, pos, f = 0.0, 0.0, None
    while t < spinup - 1e-9:
        s = speed * (0.5 * (1 - math.cos(math.pi * min(t + dt_out, ramp) / ramp)) if t + dt_out < ramp else 1.0)
        pos += 0.5 * dt_out * (s + (speed * (0.5 * (1 - math.cos(math.pi * min(t, ramp) / ramp))) if t < ramp else speed))
        f = moordyn.Step(system, [0.0, y0 + pos, 0.0], [0.0, s, 0.0], t, dt_out)
        t += dt_out
    return y0 + pos, t, f


def fly_plan(problem_path, plan_dir):
    """The plan's helm track flown in MoorDyn on the check grid; prints the section's depth
    range against the band and the plan's own check."""
    import moordyn

    problem = json.load(open(problem_path))
    scene_ref = problem["scene"]
    scene = scene_ref if isinstance(scene_ref, dict) else json.load(open(os.path.join(os.path.dirname(problem_path), scene_ref)))
    check = json.load(open(os.path.join(plan_dir, "verification.json")))
    segs = check.get("segments") or 4 * problem["planning"]["segments"]
    band = problem["constraints"]["depth_band_m"]
    helm = read_columns(os.path.join(plan_dir, "helm.csv"), ("t_s", "x_m", "y_m"))
    speed = scene["tow_point"]["start"]["speed_m_s"]
    dtm = float(os.environ.get("MOORDYN_DT", "2e-3"))
    dt_out = 1.0
    spinup = 1500.0
    y0 = -speed * spinup * (1.0 / 6.0 + 2.0 / 3.0)
    path = os.path.join(ROOT, "target", "peer-moordyn-plan.txt")
    moordyn_file(path, scene, segs, dtm, y0)
    system = moordyn.Create(path)
    moordyn.Init(system, [0.0, y0, 0.0], [0.0, 0.0, 0.0])
    offset, t, _ = spin_up(system, speed, y0, spinup, dt_out)
    # Line 1 is the tow cable, line 2 the array (the default section).
    line = moordyn.GetLine(system, 1 if problem["constraints"].get("section") == "tow cable" else 2)
    n_nodes = moordyn.GetLineN(line) + 1
    deepest, shallowest = -math.inf, math.inf
    wall = time.perf_counter()
    k, tm, end = 0, 0.0, helm[-1][0]
    while tm < end - 1e-9:
        tm = min(tm + dt_out, end)
        while k + 1 < len(helm) - 1 and helm[k + 1][0] < tm:
            k += 1
        (t0, x0, yy0), (t1, x1, y1) = helm[k], helm[k + 1]
        a = (tm - t0) / (t1 - t0)
        x = [x0 + a * (x1 - x0), offset + yy0 + a * (y1 - yy0), 0.0]
        v = [(x1 - x0) / (t1 - t0), (y1 - yy0) / (t1 - t0), 0.0]
        moordyn.Step(system, x, v, t, dt_out)
        t += dt_out
        for i in range(n_nodes):
            z = -moordyn.GetLineNodePos(line, i)[2]
            deepest, shallowest = max(deepest, z), min(shallowest, z)
    wall = time.perf_counter() - wall
    moordyn.Close(system)
    plan = json.load(open(os.path.join(plan_dir, "plan.json")))
    print(f"| {problem.get('name', problem_path)} ({plan['time_s']:.1f} s) | band (m) | towcable check | MoorDyn | MoorDyn margin (m) |")
    print("|---|---|---|---|---|")
    print(f"| deepest (m) | {band[1]} | {check['deepest_m']:.2f} | {deepest:.2f} | {band[1] - deepest:+.2f} |")
    print(f"| shallowest (m) | {band[0]} | {check['shallowest_m']:.2f} | {shallowest:.2f} | {shallowest - band[0]:+.2f} |")
    print(f"\nMoorDyn {segs} segments, dtM = {dtm} s (RK2), tension only, weights in water from mass and")
    print(f"diameter (the array's 0.96 N/m against the scene's 1.0); {end:.0f} s flown in {wall:.1f} s.")


def run_moordyn(scene, legs, speed, segs, dtm, dt_out, spinup):
    import moordyn

    path = os.path.join(ROOT, "target", "peer-moordyn.txt")
    # The spin-up ramp covers spinup/3 * speed / 2 + 2 spinup/3 * speed metres before t = 0.
    y0 = -speed * spinup * (1.0 / 6.0 + 2.0 / 3.0)
    moordyn_file(path, scene, segs, dtm, y0)
    system = moordyn.Create(path)
    x, v = [0.0, y0, 0.0], [0.0, 0.0, 0.0]
    moordyn.Init(system, x, v)
    drogue = moordyn.GetPoint(system, 3)
    offset, t, f = spin_up(system, speed, y0, spinup, dt_out)
    rows = []
    wall = time.perf_counter()
    steps = int(round(scene["discretisation"]["duration_s"] / dt_out))
    for k in range(steps + 1):
        tm = k * dt_out
        (px, py, _), (vx, vy, _) = vessel(tm, legs, speed)
        x, v = [px, py + offset, 0.0], [vx, vy, 0.0]
        if k > 0:
            f = moordyn.Step(system, x, v, t, dt_out)
            t += dt_out
        z = moordyn.GetPointPos(drogue)[2]
        rows.append((tm, -z, math.sqrt(sum(c * c for c in f))))
    wall = time.perf_counter() - wall
    moordyn.Close(system)
    return rows, wall


def run_towcable(problem, out):
    subprocess.check_call(["cargo", "build", "--release", "-q"], cwd=ROOT)
    exe = os.path.join(ROOT, "target", "release", "towcable")
    subprocess.check_call([exe, "simulate", problem, "--out", out, "--quiet"], cwd=ROOT)
    rows = read_columns(os.path.join(out, "timeseries.csv"), ("t_s", "tail_depth_m", "tow_tension_n"))
    with open(os.path.join(out, "summary.json")) as f:
        wall = json.load(f)["wall_time_s"]
    return rows, wall


def main():
    ensure_moordyn()
    if len(sys.argv) == 4 and sys.argv[1] == "--plan":
        return fly_plan(sys.argv[2], sys.argv[3])
    problem = os.path.join(ROOT, "problems", "u-turn.json")
    scene = json.load(open(problem))
    # MoorDyn derives the weight in water from mass and diameter, (m - rho pi d^2/4) g; the
    # scene's weights are rounded (the array's 1.0 N/m is 0.96 N/m that way). Give towcable the
    # same weights so the two codes see the same cable.
    rho, g = scene["water"]["density_kg_m3"], scene["water"]["gravity_m_s2"]
    for sec in scene["cable"]["sections"]:
        sec["weight_in_water_n_m"] = (sec["mass_kg_m"] - rho * math.pi * sec["diameter_m"] ** 2 / 4) * g
    if "SEGMENTS" in os.environ:
        scene["discretisation"]["segments"] = int(os.environ["SEGMENTS"])
    problem = os.path.join(ROOT, "target", "peer-problem.json")
    json.dump(scene, open(problem, "w"))
    legs = []
    for leg in scene["tow_point"]["legs"]:
        if "hold" in leg:
            legs.append(("hold", leg["hold"]["duration_s"], 0.0))
        else:
            t = leg["turn"]
            legs.append(("turn", t["by_deg"] / t["rate_deg_s"], t["rate_deg_s"]))
    speed = scene["tow_point"]["start"]["speed_m_s"]
    segs = scene["discretisation"]["segments"]
    dt_out = scene["discretisation"]["time_step_s"]
    # 2 ms: stable on this grid (100 segments), and the same results as 1, 0.5 and 0.25 ms to 0.01 m.
    dtm = float(os.environ.get("MOORDYN_DT", "2e-3"))
    tc, tc_wall = run_towcable(problem, os.path.join(ROOT, "target", "peer-towcable"))
    md, md_wall = run_moordyn(scene, legs, speed, segs, dtm, dt_out, spinup=1500.0)
    n = min(len(tc), len(md))
    dd = max(abs(tc[k][1] - md[k][1]) for k in range(n))
    dt_ = max(abs(tc[k][2] - md[k][2]) / md[k][2] for k in range(n))
    print(f"| quantity | towcable | MoorDyn | difference |")
    print(f"|---|---|---|---|")
    print(f"| straight tow: tail depth (m) | {tc[0][1]:.2f} | {md[0][1]:.2f} | {tc[0][1] - md[0][1]:+.2f} |")
    print(f"| straight tow: tow tension (N) | {tc[0][2]:.0f} | {md[0][2]:.0f} | {100 * (tc[0][2] / md[0][2] - 1):+.2f} % |")
    deep_tc = max(r[1] for r in tc[:n])
    deep_md = max(r[1] for r in md[:n])
    print(f"| u-turn: deepest tail (m) | {deep_tc:.2f} | {deep_md:.2f} | {deep_tc - deep_md:+.2f} |")
    print(f"| u-turn: final tail depth (m) | {tc[n - 1][1]:.2f} | {md[n - 1][1]:.2f} | {tc[n - 1][1] - md[n - 1][1]:+.2f} |")
    print(f"| u-turn: final tow tension (N) | {tc[n - 1][2]:.0f} | {md[n - 1][2]:.0f} | {100 * (tc[n - 1][2] / md[n - 1][2] - 1):+.2f} % |")
    print(f"| u-turn: largest difference over time | | | depth {dd:.2f} m, tension {100 * dt_:.2f} % |")
    print(f"| u-turn wall time, 900 s simulated (s) | {tc_wall:.3f} | {md_wall:.2f} | MoorDyn / towcable = {md_wall / tc_wall:.0f} |")
    print(f"| real-time factor | {900 / tc_wall:.0f}x | {900 / md_wall:.1f}x | |")
    print(f"\nMoorDyn {segs} segments, dtM = {dtm} s (RK2), coupling step {dt_out} s; towcable dt {dt_out} s.")


if __name__ == "__main__":
    main()
