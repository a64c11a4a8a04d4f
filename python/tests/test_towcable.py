"""The Python package against the command line, on the shipped problems."""

import csv
import json
import os
import subprocess
import tempfile
import threading

import numpy as np
import pytest

import towcable

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
UTURN = os.path.join(ROOT, "problems", "u-turn.json")


def cli():
    exe = os.environ.get("TOWCABLE_BIN", os.path.join(ROOT, "target", "release", "towcable"))
    if not os.path.exists(exe):
        pytest.skip("the towcable binary is not built (cargo build --release)")
    return exe


def test_simulate_equals_the_command_line():
    run = towcable.simulate(UTURN)
    assert run.status == "completed"
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([cli(), "simulate", UTURN, "--out", d, "--quiet"], check=True)
        with open(os.path.join(d, "timeseries.csv")) as f:
            rows = list(csv.DictReader(f))
        with open(os.path.join(d, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(d, "shapes.csv")) as f:
            shape_times = sorted({float(r["t_s"]) for r in csv.DictReader(f)})
    assert len(rows) == len(run.timeseries["t_s"])
    for col in ["t_s", "tail_depth_m", "tow_tension_n", "min_tension_n", "tail_x_m", "tail_y_m"]:
        cli_values = np.array([float(r[col]) for r in rows])
        assert np.max(np.abs(cli_values - run.timeseries[col])) <= 1e-9 * max(1.0, np.max(np.abs(cli_values))), col
    assert run.summary["extremes"] == summary["extremes"]
    assert [s["t_s"] for s in run.shapes] == shape_times
    assert len(run.shapes[-1]["depth_m"]) == 101


def test_results_write_and_open_their_report(tmp_path, monkeypatch):
    run = towcable.simulate(UTURN)
    # The same page the command line writes beside its files.
    subprocess.run([cli(), "simulate", UTURN, "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    with open(tmp_path / "cli" / "report.html", encoding="utf-8") as f:
        assert run.report_html == f.read()
    path = run.write_report(str(tmp_path))
    assert path == str(tmp_path / "report.html") and os.path.getsize(path) == len(run.report_html.encode())
    opened = []
    import webbrowser

    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url))
    shown = run.open_report(str(tmp_path / "shown.html"))
    assert opened == ["file://" + shown] and os.path.exists(shown)
    assert towcable.steady(UTURN).report_html is None
    with pytest.raises(ValueError):
        towcable.steady(UTURN).write_report(str(tmp_path / "none.html"))


def test_simulate_carries_the_winchs_scope():
    run = towcable.simulate(os.path.join(ROOT, "problems", "pay-out.json"))
    assert run.status == "completed"
    scope = run.timeseries["scope_m"]
    assert scope[0] == 1000.0 and abs(scope[-1] - 1100.0) < 1e-9
    assert np.all(np.diff(scope) >= 0.0)
    assert abs(run.shapes[-1]["s_m"][-1] - 1400.0) < 1e-9
    assert "scope_m" not in towcable.steady(UTURN).timeseries


def test_plan_carries_the_winchs_scope():
    result = towcable.plan(os.path.join(ROOT, "problems", "slow-down-turn-shallow-winch.json"))
    assert result.verification["passed"]
    scope = result.helm["scope_m"]
    assert abs(scope[0] - 1000.0) < 1e-9 and abs(scope[-1] - 1000.0) < 1e-3
    assert np.min(scope) < 950.0
    assert "winch_m_s" in result.helm
    assert abs(result.plan["vessel"][-1]["scope_m"] - 1000.0) < 1e-3
    # The check flew the planned scope: hauled in below 950 m, within the drum's 600-1300 m.
    least, greatest = result.verification["scope_m"]
    assert 600.0 - 1e-6 <= least < 950.0 and 1000.0 - 1e-6 <= greatest <= 1300.0 + 1e-6
    # Sampled at other times than the helm (the check's steps), near the turning points the
    # two differ by at most half the drum's acceleration times a step squared.
    assert abs(least - np.min(scope)) < 1.0 and abs(greatest - np.max(scope)) < 1.0


def test_a_dict_and_a_path_give_the_same_result():
    with open(UTURN) as f:
        scene = json.load(f)
    a, b = towcable.steady(UTURN), towcable.steady(scene)
    assert a.summary["extremes"] == b.summary["extremes"]
    assert np.array_equal(a.shapes[0]["depth_m"], b.shapes[0]["depth_m"])


def test_a_bad_field_is_named():
    with open(UTURN) as f:
        scene = json.load(f)
    scene["cable"]["sections"][0]["diameter_m"] = -1
    with pytest.raises(towcable.SceneError) as e:
        towcable.simulate(scene)
    assert isinstance(e.value, ValueError)
    assert "cable.sections[0].diameter_m" in str(e.value)
    assert e.value.path == "cable.sections[0].diameter_m"


def test_a_failed_run_is_a_result():
    run = towcable.simulate(os.path.join(ROOT, "problems", "stop.json"))
    assert run.status == "failed"
    assert "slack" in run.summary["failure"]["reason"]
    assert len(run.timeseries["t_s"]) > 10


def test_two_threads_give_two_correct_results():
    with open(UTURN) as f:
        scene = json.load(f)
    fast = dict(scene, tow_point=dict(scene["tow_point"], start=dict(scene["tow_point"]["start"], speed_m_s=3.5)))
    alone = [towcable.simulate(scene), towcable.simulate(fast)]
    out = [None, None]

    def work(i, s):
        out[i] = towcable.simulate(s)

    threads = [threading.Thread(target=work, args=(0, scene)), threading.Thread(target=work, args=(1, fast))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got, want in zip(out, alone):
        assert np.array_equal(got.timeseries["tail_depth_m"], want.timeseries["tail_depth_m"])
    assert out[0].summary["extremes"] != out[1].summary["extremes"]


def test_plan_gives_the_plan_its_check_and_the_helm():
    res = towcable.plan(os.path.join(ROOT, "problems", "line-turn-on-line.json"))
    assert res.status in ("converged", "stalled", "iteration_limit")
    assert res.verification["passed"] is True
    assert res.helm["t_s"][0] == 0.0 and "lat_deg" in res.helm
    assert len(res.plan["t_s"]) == len(res.plan["vessel"])
    assert res.model["planned_with"] == "reduced" and res.model["reason"] == "as planning.effects asks"
    # The check flown in sampled worlds: an exact world is the check itself; a current is seen.
    problem = os.path.join(ROOT, "problems", "line-turn-on-line.json")
    exact = towcable.ensemble(problem, res, runs=2, seed=3)
    assert exact.summary["runs"] == 2 and exact.pass_fraction == 1.0
    assert abs(exact.runs[0]["deepest_m"] - res.verification["deepest_m"]) < 1e-9
    with open(problem, encoding="utf-8") as f:
        spec = json.load(f)
    spec["scene"] = os.path.join(ROOT, "problems", spec["scene"])
    spec["uncertainty"] = {"current_speed_m_s": {"range": [0.2, 0.3]}, "current_direction_deg": {"range": [80, 100]}}
    moved = towcable.ensemble(spec, res, runs=3, seed=3)
    assert moved.summary["runs"] == 3
    assert all(0.2 <= r["sample"]["current_speed_m_s"] <= 0.3 for r in moved.runs)
    again = towcable.ensemble(spec, res.check_scene, runs=3, seed=3)
    assert [r["deepest_m"] for r in again.runs] == [r["deepest_m"] for r in moved.runs]
    # Both carry their report page: the plan's lists its checks, the ensemble's its runs.
    for name in [c["name"] for c in res.verification["checks"]]:
        assert '"name":"%s"' % name in res.report_html
    assert '"kind":"ensemble"' in moved.report_html and '"runs":3' in moved.report_html
    # The open-loop page animates a run, flown again: its frames are there.
    assert '"shown_run":null' not in moved.report_html and '"frames":{"t":[0.0,' in moved.report_html


def _sea():
    problem = os.path.join(ROOT, "problems", "line-turn-sea.json")
    return problem, towcable.plan(problem)


def test_fly_closes_the_loop_and_shards_merge_to_the_whole():
    problem, res = _sea()
    assert res.verification["passed"] is True
    run = towcable.fly(problem, res, world=3, seed=1)
    assert run.summary["world"]["run"] == 3 and len(run.replans) > 5
    assert run.series["t_s"][0] < 0 and np.all(np.isfinite(run.series["est_drag_scale"]))
    assert "scope_m" not in run.series and '"kind":"fly"' in run.report_html
    # Shards of a closed-loop ensemble merge to the same runs as one process.
    whole = towcable.ensemble(problem, res, runs=2, seed=1, closed_loop=True)
    parts = [towcable.ensemble(problem, res, runs=2, seed=1, closed_loop=True, shard=(i, 2)) for i in (1, 2)]
    merged = towcable.merge(parts)
    drop = ("closed_loop",)
    strip = lambda r: {k: v for k, v in r.items() if k not in drop}
    assert [strip(r) for r in merged.runs] == [strip(r) for r in whole.runs]
    assert merged.summary["passed"] == whole.summary["passed"]
    assert [r["closed_loop"]["replans"] for r in merged.runs] == [r["closed_loop"]["replans"] for r in whole.runs]
    # Every re-plan is taken, kept (the rest of the last plan flown on) or neither.
    kept = [r["closed_loop"]["replans_kept"] for r in whole.runs]
    assert [r["closed_loop"]["replans_kept"] for r in merged.runs] == kept
    assert all(r["closed_loop"]["replans_taken"] + k <= r["closed_loop"]["replans"] for r, k in zip(whole.runs, kept))


def test_dask_runs_the_shards_of_a_closed_loop_ensemble():
    distributed = pytest.importorskip("dask.distributed")
    problem, res = _sea()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        with distributed.Client(cluster) as client:
            futures = [
                client.submit(towcable.ensemble, problem, res.plan, 2, 1, True, (i, 2), pure=False) for i in (1, 2)
            ]
            merged = towcable.merge(client.gather(futures))
    whole = towcable.ensemble(problem, res, runs=2, seed=1, closed_loop=True)
    assert [r["run"] for r in merged.runs] == [0, 1]
    assert [r["passed"] for r in merged.runs] == [r["passed"] for r in whole.runs]
    assert [r["deepest_m"] for r in merged.runs] == [r["deepest_m"] for r in whole.runs]


def test_survey_equals_the_command_line():
    """A three-line survey from a dict: every turn verified, the same survey.json as the CLI's."""
    spec = {
        "name": "three lines",
        "problem": os.path.join(ROOT, "problems", "line-turn.json"),
        "start_utc": "2026-06-01T06:00:00Z",
        "lines": {"pattern": {"start": {"lat_deg": 57.5, "lon_deg": 1.25}, "heading_deg": 0,
                              "length_m": 1500, "spacing_m": 500, "count": 3, "side": "starboard"}},
        "run_in_m": 300, "run_out_m": 200, "cross_track_m": 10,
    }
    with tempfile.TemporaryDirectory() as d:
        res = towcable.survey(spec, out=os.path.join(d, "py"))
        assert res.verified and len(res.turns) == 2
        assert res.helm["t_s"][0] == 0.0 and res.waypoints[-1]["name"] == "L3 end"
        assert os.path.exists(os.path.join(d, "py", "route.rtz"))
        path = os.path.join(d, "survey.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(spec, f)
        subprocess.run([cli(), "-q", "survey", path, "--out", os.path.join(d, "cli")], check=True)
        with open(os.path.join(d, "cli", "survey.json"), encoding="utf-8") as f:
            assert json.load(f) == res.summary
    with pytest.raises(towcable.SceneError, match="run_in_m"):
        towcable.survey({**spec, "run_in_m": -1})


def test_vtk_shapes_read_back_in_meshio_and_in_vtks_reader():
    """`simulate --vtk`: every output time's .vtu read by meshio and by VTK's XML reader (the one
    ParaView opens .vtu with) gives shapes.csv's nodes and tensions; the .pvd lists the times."""
    import xml.etree.ElementTree as ET

    import meshio
    import vtk

    with tempfile.TemporaryDirectory() as d:
        subprocess.run([cli(), "-q", "simulate", UTURN, "--vtk", "--out", d], check=True)
        with open(os.path.join(d, "shapes.csv"), newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        times = sorted({float(r["t_s"]) for r in rows})
        sets = ET.parse(os.path.join(d, "shapes.pvd")).getroot().findall("./Collection/DataSet")
        assert [float(s.get("timestep")) for s in sets] == times
        for s in (sets[0], sets[len(sets) // 2], sets[-1]):
            t, path = float(s.get("timestep")), os.path.join(d, s.get("file"))
            at = [r for r in rows if float(r["t_s"]) == t]
            xyz = np.array([[float(r["x_m"]), float(r["y_m"]), -float(r["depth_m"])] for r in at])
            tension = np.array([float(r["tension_n"]) for r in at])
            m = meshio.read(path)
            assert np.allclose(m.points, xyz, atol=1e-6)
            assert np.allclose(m.point_data["tension_n"], tension, rtol=1e-9)
            assert np.allclose(m.point_data["depth_m"], -xyz[:, 2], atol=1e-6)
            assert m.cells[0].type == "line" and len(m.cells[0].data) == len(at) - 1
            assert set(np.unique(m.point_data["section"])) == {0.0, 1.0}
            reader = vtk.vtkXMLUnstructuredGridReader()
            reader.SetFileName(path)
            reader.Update()
            grid = reader.GetOutput()
            assert grid.GetNumberOfPoints() == len(at) and grid.GetNumberOfCells() == len(at) - 1
            assert grid.GetCell(0).GetCellType() == vtk.VTK_LINE
            assert abs(grid.GetPointData().GetArray("tension_n").GetValue(0) - tension[0]) < 1e-6 * tension[0]
