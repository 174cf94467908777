"""Compares two trees of outputs file by file, as scripts/byte_identity.sh needs: a JSON file
without what timing changes (step_time_ms, real_time_factor, elapsed_s), summary.csv without its
step-time and real-time columns, *.stdout and logs/ not at all (timings), every other file byte
for byte. A summary.json that differs only by the format_version a newer build records (and the
base's lacks) is counted apart, not as a difference. Prints each file that differs or is missing,
then the counts; exits 1 when any differs.

    tool.py compare_trees BASE NEW [WHO]
"""
import csv
import json
import os
import sys

TIMING_KEYS = ("step_time_ms", "real_time_factor", "elapsed_s")


def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k not in TIMING_KEYS}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o


def untimed(path):
    """The file's content without its timing, or None where it is not compared."""
    rel = path.replace(os.sep, "/")
    if rel.endswith(".stdout") or "/logs/" in rel:
        return None
    if rel.endswith(".json"):
        with open(path) as f:
            return json.dumps(strip(json.load(f)), indent=1, sort_keys=True)
    if rel.endswith("/summary.csv"):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        keep = [
            i for i, h in enumerate(rows[0]) if "step_median" not in h and "step_p95" not in h and "real_time" not in h
        ]
        return "\n".join(",".join(r[i] for i in keep) for r in rows)
    with open(path, "rb") as f:
        return f.read()


def only_version_added(base, new):
    """True when `new` is the JSON of `base` plus a top-level format_version that `base` lacks."""
    if not base.endswith("summary.json"):
        return False
    with open(base) as f:
        b = json.load(f)
    with open(new) as f:
        n = json.load(f)
    if not isinstance(b, dict) or not isinstance(n, dict) or "format_version" in b or "format_version" not in n:
        return False
    del n["format_version"]
    return strip(b) == strip(n)


def files(root):
    out = []
    for d, _, names in os.walk(root):
        out += [os.path.relpath(os.path.join(d, n), root) for n in names]
    return sorted(out)


def main():
    base, new = sys.argv[1], sys.argv[2]
    who = sys.argv[3] if len(sys.argv) > 3 else "compare_trees"
    bad = versioned = 0
    ours = files(base)
    for rel in ours:
        g = os.path.join(new, rel)
        if not os.path.exists(g):
            print(f"missing in new: {rel}")
            bad += 1
        elif untimed(os.path.join(base, rel)) != untimed(g):
            if only_version_added(os.path.join(base, rel), g):
                versioned += 1
                continue
            print(f"differs: {rel}")
            bad += 1
    # The sweep's lock file (empty once released) is new with the sweep lock.
    extra = [r for r in files(new) if not os.path.exists(os.path.join(base, r)) and os.path.basename(r) != ".lock"]
    if extra:
        print("only in new: " + " ".join(extra))
        bad += 1
    added = f", {versioned} differ only by the format_version added to summary.json" if versioned else ""
    print(f"{who}: {len(ours)} files compared, {bad} differ{added} ({os.path.dirname(os.path.abspath(base))})")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
