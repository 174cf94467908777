"""The run directory and the sweep directory, read through the C++ module's own names and rule.

File names, CSV columns and the completeness rule come from include/dropout_mpc/experiment/
run_directory.hpp (bound by _core); summary.csv's rows come from the sweep's own gatherer. Nothing
here spells a column or decides when a run is complete.
"""
import json
import os

from . import _core

_NAMES = _core.run_dir_names()
FILES = _NAMES["files"]  # "trajectory" -> "trajectory.csv", ...
COLUMNS = _NAMES["columns"]  # file -> its columns (uncertainty.csv: the fixed ones)
UNCERTAINTY_VELOCITY_COLUMNS = _NAMES["uncertainty_velocity_columns"]
CONTROLLER_FILES = tuple(_NAMES["controller_files"])  # required of a run of this build's format version
# The table of run files: key, name, scope ("run" or "controller"), required_since (the format
# version from which a complete run holds it; None: never required), written_by.
RUN_FILES = tuple(_NAMES["run_files"])
FORMAT_VERSION = _NAMES["format_version"]  # what this build writes into summary.json
CONFIG, SUMMARY, METRICS, AUDIT = FILES["config"], FILES["summary"], FILES["metrics"], FILES["audit"]
TRAJECTORY, INPUTS, MEMBERS = FILES["trajectory"], FILES["inputs"], FILES["members"]
UNCERTAINTY, CALIBRATION, SOLVES, HORIZONS = (
    FILES["uncertainty"],
    FILES["calibration"],
    FILES["solves"],
    FILES["horizons"],
)
# read_run's DataFrames, by attribute name
TABLES = ("trajectory", "inputs", "members", "uncertainty", "calibration", "solves", "horizons")


def check_complete(run):
    """(complete, reason): the library's rule (run_dir::check_complete)."""
    return _core.check_complete(os.fspath(run))


def is_complete(run):
    return check_complete(run)[0]


def _incomplete_message(run, why):
    return f"{run}: " + ("does not exist" if why == "does not exist" else f"not a complete run directory ({why})")


def require_complete(run, who=None):
    """Raises InputError (or, with `who`, exits as a script does) naming the directory and what is missing."""
    ok, why = check_complete(run)
    if ok:
        return
    if who is None:
        raise _core.InputError(_incomplete_message(run, why))
    raise SystemExit(f"{who}: " + _incomplete_message(run, why))


def _json(path):
    with open(path) as f:
        return json.load(f)


def config(run):
    return _json(os.path.join(run, CONFIG))


def summary(run):
    return _json(os.path.join(run, SUMMARY))


def metrics(run, controller):
    return _json(os.path.join(run, controller, METRICS))


def controllers(run):
    """The controllers a complete run ran, in summary.json's order."""
    return list(summary(run)["controllers"])


def csv_rows(run, controller, name):
    """The rows of <run>/<controller>/<name> as dicts of text fields."""
    import csv

    with open(os.path.join(run, controller, name), newline="") as f:
        return list(csv.DictReader(f))


def sweep_runs(sweep, scenario=None):
    """The complete run directories <sweep>/<scenario>/<job> of a sweep (of one scenario if given),
    sorted by path."""
    out = []
    for sc in sorted(os.listdir(sweep)) if os.path.isdir(sweep) else []:
        sd = os.path.join(sweep, sc)
        if not os.path.isdir(sd) or sc in ("logs", "slurm") or scenario not in (None, sc):
            continue
        for job in sorted(os.listdir(sd)):
            d = os.path.join(sd, job)
            if is_complete(d):
                out.append(d)
    return out


def read_csv(path, columns=None):
    """A run directory CSV as a DataFrame of exact doubles (the files print shortest round trip).
    With `columns`, the header must start with them (InputError naming the file otherwise)."""
    import pandas as pd

    df = pd.read_csv(path, float_precision="round_trip")
    if columns is not None and list(df.columns[: len(columns)]) != list(columns):
        raise _core.InputError(f"{path}: expected the columns {','.join(columns)}, got {','.join(df.columns)}")
    return df


class Run:
    """A complete run directory: `config` and `summary` (dicts), `controllers`, and per file a
    DataFrame over every controller with a leading `controller` column (`trajectory`, `inputs`,
    `members`, `uncertainty`, `calibration`, `solves`; `horizons` when the run kept them), and
    `metrics`: each controller's metrics.json."""

    def __init__(self, path):
        import pandas as pd

        require_complete(path)
        self.path = os.fspath(path)
        self.config = config(self.path)
        self.summary = summary(self.path)
        self.controllers = list(self.summary["controllers"])
        self.metrics = {c: metrics(self.path, c) for c in self.controllers}
        for table in TABLES:
            name, frames = FILES[table], []
            for c in self.controllers:
                p = os.path.join(self.path, c, name)
                if name == HORIZONS and not os.path.exists(p):
                    continue  # only with output.horizons
                df = read_csv(p, COLUMNS[name])
                df.insert(0, "controller", c)
                frames.append(df)
            setattr(self, table, pd.concat(frames, ignore_index=True) if frames else None)

    def __repr__(self):
        return f"Run({self.path!r}, controllers={self.controllers})"


def read_run(path):
    """A complete run directory as DataFrames (Run); InputError when it is not complete."""
    return Run(path)


def _metric_columns(t):
    """summary.csv's metric columns of a sweep table: <controller>_<metric>, every controller some job ran."""
    return [f"{c}_{m}" for c in t["controllers"] for m in t["metrics"]]


def _head(t, r):
    """A job's scenario, job, seed, grid values and its run's warnings count."""
    return {
        "scenario": r["scenario"],
        "job": r["job"],
        "seed": r["seed"],
        **dict(zip(t["keys"], r["params"])),
        "warnings": r["warnings"],
    }


def reached(row, controller):
    """Whether a summary.csv row (sweep_rows) says `controller` reached the goal."""
    return row[f"{controller}_reached"] in ("1", "true")


def sweep_rows(path):
    """summary.csv's rows, as dicts of text exactly as `summarize` writes them, gathered by the
    library from the sweep's complete run directories now (nothing read from summary.csv, nothing
    written). InputError when `path` is not a directory."""
    t = _core.sweep_table(os.fspath(path))
    cols = _metric_columns(t)
    return [
        {
            **_head(t, r),
            "seed": str(r["seed"]),
            "warnings": str(r["warnings"]),
            **{c: _core.format_number(r["value"][c]) for c in cols},
        }
        for r in t["rows"]
    ]


def read_sweep(path, wide=False):
    """A sweep directory's finished jobs as a DataFrame, gathered by the library as `summarize`
    gathers summary.csv, without writing anything. Long form (default): one row per job and
    controller it ran: scenario, job, seed, the grid keys, controller, then every metric. wide:
    summary.csv's own layout (one row per job, <controller>_<metric> columns)."""
    import pandas as pd

    t = _core.sweep_table(os.fspath(path))
    keys, metrics_ = t["keys"], t["metrics"]
    if wide:
        cols = _metric_columns(t)
        rows = [{**_head(t, r), **{c: r["value"][c] for c in cols}} for r in t["rows"]]
    else:
        rows = [
            {**_head(t, r), "controller": c, **{m: r["value"][f"{c}_{m}"] for m in metrics_}}
            for r in t["rows"]
            for c in r["ran"]
        ]
        cols = ["controller", *metrics_]
    cols = ["scenario", "job", "seed", *keys, "warnings", *cols]
    df = pd.DataFrame(rows, columns=cols)
    for k in keys:  # grid values are text in the table; numbers where they all are
        try:
            df[k] = pd.to_numeric(df[k])
        except (ValueError, TypeError):
            pass
    return df
