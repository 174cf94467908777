"""The run directory as the scripts read it: its file names, its one completeness rule, and readers.

The names and the rule are those of the C++ module (include/dropout_mpc/experiment/run_directory.hpp);
the test RunDirectory.ThePythonReaderHasTheLibrarysNamesAndRule holds this file to it. A script
imports it (scripts/ is on sys.path when a script runs) instead of spelling a file name or the rule.
"""
import csv
import json
import os
import sys

CONFIG = "config.json"
SUMMARY = "summary.json"
TRAJECTORY = "trajectory.csv"
INPUTS = "inputs.csv"
MEMBERS = "members.csv"
UNCERTAINTY = "uncertainty.csv"
CALIBRATION = "calibration.csv"
SOLVES = "solves.csv"
HORIZONS = "horizons.csv"
METRICS = "metrics.json"
AUDIT = "audit.json"
# The files every controller directory of a complete run holds (horizons.csv aside).
CONTROLLER_FILES = (TRAJECTORY, INPUTS, MEMBERS, UNCERTAINTY, CALIBRATION, SOLVES, METRICS)


def check_complete(run):
    """(complete, reason): summary.json (written last) parses, and config.json and every file of
    every controller it names stand beside it. A summary.json alone is not complete."""
    if not os.path.isdir(run):
        return False, "not a directory" if os.path.exists(run) else "does not exist"
    path = os.path.join(run, SUMMARY)
    if not os.path.exists(path):
        return False, "no summary.json"
    try:
        with open(path) as f:
            s = json.load(f)
    except (OSError, ValueError) as e:
        return False, f"summary.json does not parse: {e}"
    if not os.path.exists(os.path.join(run, CONFIG)):
        return False, "summary.json stands without config.json"
    ctrls = s.get("controllers") if isinstance(s, dict) else None
    if not isinstance(ctrls, dict) or not ctrls:
        return False, "summary.json names no controllers"
    for name in ctrls:
        for f in CONTROLLER_FILES:
            if not os.path.exists(os.path.join(run, name, f)):
                return False, f"summary.json stands without {name}/{f}"
    return True, ""


def is_complete(run):
    return check_complete(run)[0]


def require_complete(run, who):
    """Exits with one line naming the directory and what is missing, as the C++ readers do."""
    ok, why = check_complete(run)
    if not ok:
        sys.exit(f"{who}: {run}: " + ("does not exist" if why == "does not exist"
                                      else f"not a complete run directory ({why})"))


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
    with open(os.path.join(run, controller, name), newline="") as f:
        return list(csv.DictReader(f))


def sweep_runs(sweep):
    """The complete run directories <sweep>/<scenario>/<job> of a sweep, sorted by path."""
    out = []
    for scenario in sorted(os.listdir(sweep)) if os.path.isdir(sweep) else []:
        sd = os.path.join(sweep, scenario)
        if not os.path.isdir(sd) or scenario in ("logs", "slurm"):
            continue
        for job in sorted(os.listdir(sd)):
            d = os.path.join(sd, job)
            if is_complete(d):
                out.append(d)
    return out


if __name__ == "__main__":
    # For the C++ test: the names, and the verdict on the directories given.
    print(json.dumps({"controller_files": list(CONTROLLER_FILES),
                      "verdicts": [list(check_complete(d)) for d in sys.argv[1:]]}))
