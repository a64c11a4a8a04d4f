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

__all__ = ["SceneError", "RunResult", "PlanResult", "steady", "simulate", "plan"]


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


def _arrays(columns):
    return {k: np.asarray(v) for k, v in (columns or {}).items()}


class RunResult:
    """A simulation or steady tow: `summary` (the content of summary.json), `timeseries`
    (numpy arrays keyed by timeseries.csv's columns) and `shapes` (one dict of arrays per
    output time: t_s, s_m, x_m, y_m, depth_m, tension_n)."""

    def __init__(self, data):
        self.summary = data["summary"]
        self.timeseries = _arrays(data["timeseries"])
        self.shapes = [{k: (np.asarray(v) if isinstance(v, list) else v) for k, v in s.items()} for s in data["shapes"]]

    @property
    def status(self):
        """`completed`, `failed` or `interrupted`: a failed run is a result, not an exception."""
        return self.summary["status"]

    def to_pandas(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.timeseries)


class PlanResult:
    """A planned maneuver: `plan` and `verification` (the content of plan.json and
    verification.json) and `helm` (numpy arrays keyed by helm.csv's columns)."""

    def __init__(self, data):
        self.plan = data["plan"]
        self.verification = data["verification"]
        self.helm = _arrays(data["helm"])

    @property
    def status(self):
        return self.plan["status"]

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
