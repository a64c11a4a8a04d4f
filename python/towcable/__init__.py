"""towcable: simulate a towed cable and array, and plan the vessel's maneuvers.

The same JSON the command line takes, from Python: a scene or problem is a path to a file or a
dict. Results carry the same content as the command line's files, with numpy arrays::

    import towcable
    run = towcable.simulate("problems/u-turn.json")
    run.summary["status"], run.timeseries["tail_depth_m"].max()

The work runs with the GIL released, so threads (concurrent.futures, Dask, Ray) run several
simulations in parallel. Bad input raises `SceneError` (a `ValueError`) naming the field.
"""

import json
import os

import numpy as np

from ._towcable import SceneError
from . import _towcable

__all__ = [
    "SceneError",
    "RunResult",
    "PlanResult",
    "EnsembleResult",
    "FlyResult",
    "SurveyResult",
    "steady",
    "simulate",
    "plan",
    "ensemble",
    "merge",
    "fly",
    "survey",
]


def _document(x):
    """JSON text and the directory relative paths in it are read from."""
    if isinstance(x, dict):
        return json.dumps(x), os.getcwd(), "<dict>"
    path = os.fspath(x)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise SceneError(f"cannot read {path}: {e}") from e
    return text, os.path.dirname(os.path.abspath(path)), path


class _Report:
    """A result with a report page (report.html, as the command line writes beside its files):
    `report_html` is the page's text."""

    report_html = None

    def write_report(self, path="report.html"):
        """Writes the report page to `path` (a file, or a directory to hold report.html);
        returns the file's path."""
        if self.report_html is None:
            raise ValueError("this result has no report page")
        path = os.fspath(path)
        if os.path.isdir(path):
            path = os.path.join(path, "report.html")
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.report_html)
        return path

    def open_report(self, path=None):
        """Writes the report page (to `path`, or to a new temporary file) and opens it in the
        web browser; returns the file's path."""
        import tempfile
        import webbrowser

        if path is None:
            fd, path = tempfile.mkstemp(prefix="towcable-", suffix=".html")
            os.close(fd)
        path = self.write_report(path)
        webbrowser.open("file://" + os.path.abspath(path))
        return path


def _arrays(columns):
    return {k: np.asarray(v) for k, v in (columns or {}).items()}


class RunResult(_Report):
    """A simulation or steady tow: `summary` (the content of summary.json), `timeseries`
    (numpy arrays keyed by timeseries.csv's columns) and `shapes` (one dict of arrays per
    output time: t_s, s_m, x_m, y_m, depth_m, tension_n)."""

    def __init__(self, data):
        self.summary = data["summary"]
        self.timeseries = _arrays(data["timeseries"])
        self.shapes = [{k: (np.asarray(v) if isinstance(v, list) else v) for k, v in s.items()} for s in data["shapes"]]
        self.report_html = data.get("report_html")

    @property
    def status(self):
        """`completed`, `failed` or `interrupted`: a failed run is a result, not an exception."""
        return self.summary["status"]

    def to_pandas(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.timeseries)


class PlanResult(_Report):
    """A planned maneuver: `plan` and `verification` (the content of plan.json and
    verification.json), `helm` (numpy arrays keyed by helm.csv's columns) and `check_scene`
    (check-scene.json: the check as a scene, what `ensemble` flies)."""

    def __init__(self, data):
        self.plan = data["plan"]
        self.verification = data["verification"]
        self.helm = _arrays(data["helm"])
        self.check_scene = data.get("check_scene")
        self.report_html = data.get("report_html")

    @property
    def status(self):
        return self.plan["status"]

    @property
    def model(self):
        """Which model made the plan and why (plan.json's `model`: `planned_with`, `effects`,
        `reason`); None when planning failed."""
        return self.plan.get("model")

    def to_pandas(self):
        """The helm schedule as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.helm)


def steady(scene):
    """The steady straight tow of a scene (a path or a dict)."""
    text, _, name = _document(scene)
    return RunResult(json.loads(_towcable.steady(text, name)))


def simulate(scene):
    """Simulates a scene (a path or a dict) from its steady tow."""
    text, _, name = _document(scene)
    return RunResult(json.loads(_towcable.simulate(text, name)))


def plan(problem):
    """Plans a problem (a path or a dict) and checks the plan with the simulator."""
    text, base, _ = _document(problem)
    return PlanResult(json.loads(_towcable.plan(text, base)))


class EnsembleResult(_Report):
    """A Monte Carlo ensemble: `summary` (as ensemble.json: runs, passed, pass_fraction,
    pass_fraction_95, the worst run) and `runs` (one dict per run, as ensemble.csv's rows)."""

    def __init__(self, data):
        self.summary = data["summary"]
        self.runs = data["runs"]
        self.report_html = data.get("report_html")

    @property
    def pass_fraction(self):
        return self.summary["pass_fraction"]


def _plan_text(plan):
    """plan.json's content as text, from a PlanResult, a dict or a path."""
    if isinstance(plan, PlanResult):
        return json.dumps(plan.plan)
    if isinstance(plan, dict):
        return json.dumps(plan)
    with open(plan) as f:
        return f.read()


def ensemble(problem, plan, runs=100, seed=1, closed_loop=False, shard=(1, 1)):
    """Flies a plan's check (a PlanResult, or its check scene as a path or dict) in `runs`
    worlds sampled from the problem's `uncertainty` with `seed`, as `towcable ensemble`.

    With `closed_loop=True` every world is flown by the problem's `control` (as `towcable
    ensemble --closed-loop`); `plan` is then a PlanResult, plan.json's content as a dict, or
    a plan.json path, and `shard=(i, n)` runs this share of the runs (runs i-1, i-1+n, ...),
    for `merge` to join."""
    text, base, _ = _document(problem)
    if closed_loop:
        i, n = shard
        out = _towcable.ensemble_closed_loop(text, base, _plan_text(plan), int(runs), int(seed), int(i), int(n))
        return EnsembleResult(json.loads(out))
    if tuple(shard) != (1, 1):
        raise ValueError("shard: the open-loop ensemble runs whole here; shard it with the command line")
    check = plan.check_scene if isinstance(plan, PlanResult) else plan
    check_text, _, _ = _document(check)
    return EnsembleResult(json.loads(_towcable.ensemble(text, base, check_text, int(runs), int(seed))))


def merge(results):
    """Joins the EnsembleResults of one closed-loop ensemble's shards: the runs in run order
    and the summary over them (as `towcable ensemble merge`)."""
    runs = sorted((r for res in results for r in res.runs), key=lambda r: r["run"])
    if len({r["run"] for r in runs}) != len(runs):
        raise ValueError("merge: a run is in two shards")
    return EnsembleResult({"summary": _summary(runs), "runs": runs})


def _wilson(k, n):
    if n == 0:
        return [0.0, 1.0]
    z = 1.959963984540054
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * (p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5 / d
    return [max(c - h, 0.0), min(c + h, 1.0)]


def _summary(runs):
    """The summary of an ensemble's runs, as ensemble.json has it (the pass counts)."""
    n = len(runs)
    passed = sum(1 for r in runs if r["passed"])
    holding = [r for r in runs if r["straight_holds"]]
    passed_holding = sum(1 for r in holding if r["passed"])
    return {
        "runs": n,
        "passed": passed,
        "pass_fraction": passed / n if n else float("nan"),
        "pass_fraction_95": _wilson(passed, n),
        "straight_breaks": n - len(holding),
        "passed_where_straight_holds": passed_holding,
        "pass_fraction_where_straight_holds": passed_holding / len(holding) if holding else float("nan"),
        "pass_fraction_where_straight_holds_95": _wilson(passed_holding, len(holding)),
    }


class FlyResult(_Report):
    """One closed-loop run: `summary` (as fly's summary.json: the bands' checks, the world,
    every re-plan, the maneuver's time) and `series` (numpy arrays of the truth, the estimate
    and the orders at every tick; `scope_m` and `ordered_winch_m_s` when the plan commands the
    winch)."""

    def __init__(self, data):
        self.summary = data["summary"]
        self.series = _arrays(data["series"])
        self.report_html = data.get("report_html")

    @property
    def passed(self):
        return self.summary["passed"]

    @property
    def replans(self):
        return self.summary["replans"]


def fly(problem, plan, world=None, seed=1):
    """Flies a plan closed loop (as `towcable fly`): the problem's `control` re-plans from
    what the vessel measures, in the nominal world or in world `world` of the ensemble with
    `seed`. `plan` is a PlanResult, plan.json's content as a dict, or a plan.json path."""
    text, base, _ = _document(problem)
    w = None if world is None else int(world)
    return FlyResult(json.loads(_towcable.fly(text, base, _plan_text(plan), w, int(seed))))


class SurveyResult:
    """A planned survey: `summary` (survey.json's content: each line and turn with its times,
    margins and verdict), `waypoints` (the vessel's route, a dict per waypoint with its ETA in s
    from the start) and `helm` (numpy arrays keyed by helm.csv's columns)."""

    def __init__(self, data):
        self.summary = data["summary"]
        self.waypoints = data["waypoints"]
        self.helm = {k: (np.asarray(v) if k not in ("time_utc", "part") else v) for k, v in data["helm"].items()}

    @property
    def verified(self):
        return self.summary["verified"]

    @property
    def turns(self):
        return self.summary["turns"]


def survey(survey, out=None):
    """Plans a whole survey (as `towcable survey`): every line change in the current of its
    hour, checked as `plan` checks. `survey` is a survey file's path or its content as a dict
    (its `problem` path then read from the working directory); with `out`, every file
    `towcable survey` writes is written there too."""
    text, base, _ = _document(survey)
    return SurveyResult(json.loads(_towcable.survey(text, base, None if out is None else os.fspath(out))))
