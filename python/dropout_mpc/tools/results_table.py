"""Prints a Markdown table of both controllers' results from run directories' summary.json.

    /usr/bin/python3 scripts/tool.py results_table results/parking results/point_goal
"""
import sys

if __name__ == "__main__" and any(a in ("-h", "--help") for a in sys.argv[1:]):
    print(__doc__.strip())
    sys.exit(0)

from .. import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's


def fmt(v, prec):
    return "-" if v is None else f"{v:.{prec}f}"


def main(dirs):
    print(
        "| scenario | controller | reached | time to goal [s] | final pos. err. [m] | final heading err. [rad] "
        "| path length [m] | control effort | step median [ms] | step p95 [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for d in dirs:
        rundir.require_complete(d, "tool.py results_table")
        s = rundir.summary(d)
        for name in ("neural_mpc", "dropout_mpc"):
            c = s["controllers"][name]
            print(
                f"| {s['scenario']} | {name} | {'yes' if c['reached_goal'] else 'no'} | {fmt(c['time_to_goal'], 2)} "
                f"| {fmt(c['final_error']['position'], 4)} | {fmt(c['final_error']['heading'], 4)} "
                f"| {fmt(c['path_length'], 3)} | {fmt(c['control_effort'], 3)} "
                f"| {fmt(c['step_time_ms']['median'], 2)} | {fmt(c['step_time_ms']['p95'], 2)} |"
            )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
