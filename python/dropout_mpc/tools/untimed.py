"""A run's file without what timing changes, for comparing two executables' outputs
(scripts/byte_identity.sh): a JSON file without step_time_ms, real_time_factor and elapsed_s
(sorted, indented), or summary.csv without its step-time and real-time columns.

    tool.py untimed FILE
"""
import csv
import json
import sys

TIMING_KEYS = ("step_time_ms", "real_time_factor", "elapsed_s")


def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k not in TIMING_KEYS}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o


path = sys.argv[1]
if path.endswith(".json"):
    with open(path) as f:
        print(json.dumps(strip(json.load(f)), indent=1, sort_keys=True))
else:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, h in enumerate(rows[0]) if "step_median" not in h and "step_p95" not in h and "real_time" not in h]
    for r in rows:
        print(",".join(r[i] for i in keep))
