"""The report of scripts/audit_defaults.sh: are the shipped configs' member solves converged?

    tool.py audit_defaults OUT ELAPSED SEEDS EVERY COMMIT
"""
import datetime
import glob
import json
import statistics
import sys
from dropout_mpc.rundir import AUDIT


def main():
    out, elapsed, seeds, every, commit = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
    print("# Are the shipped configs' member solves converged? (issue 23)\n")
    print(
        f"`scripts/audit_defaults.sh` (seeds {seeds}, every {every}th step, no multistart), run "
        f"{datetime.date.today()} "
        f"at commit {commit}, {elapsed / 60:.1f} min. rel_gap = (cost - local reference) / local reference per audited "
        "solve (docs/subcommands.md, `audit`); per run its median and p95; here the median over the runs (min-max). "
        "Discordant pairs: voter pairs whose run costs order them one way and whose local references the other, "
        "pooled over the runs' audited steps. Same basin: both members' reference solvers, started from the run's own "
        "solution, end at their local reference's cost (relative 1e-6): the run stopped short in the reference's "
        "valley, and converging would fix the order. Another basin: at least one member's run sits in another "
        "valley than its reference, so a tighter solve from the run's solution would not give the reference's order.\n"
    )
    print(
        "| scenario | member solver | runs | median_rel_gap | p95_rel_gap | members' median_spearman | "
        "discordant / voter pairs | same basin | another basin |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for sc in ("parking", "point_goal"):
        for solver, name in (
            ("box_ddp", "box_ddp, converged (default)"),
            ("slsqp", "SLSQP, budget 15 + tail blocking"),
        ):
            med, p95, sp = [], [], []
            pairs = disc = same = 0
            for f in glob.glob(f"{out}/runs/{solver}/{sc}/*/dropout_mpc/{AUDIT}"):
                a = json.load(open(f))
                med.append(a["median_rel_gap"])
                p95.append(a["p95_rel_gap"])
                pairs += a["voter_pairs"]
                disc += a["discordant_pairs"]
                same += a["discordant_same_basin"]
                if a.get("median_spearman") is not None:
                    sp.append(a["median_spearman"])

            def f(v, p):
                return f"{statistics.median(v):.{p}g} ({min(v):.{p}g} to {max(v):.{p}g})" if v else "-"

            def share(k):
                return f"{k} ({k / disc:.2f})" if disc else "0"

            print(
                f"| {sc} | {name} | {len(med)} | {f(med, 2)} | {f(p95, 2)} | {f(sp, 3)} | "
                f"{disc} / {pairs} ({disc / max(1, pairs):.3f}) | {share(same)} | {share(disc - same)} |"
            )


if __name__ == "__main__":
    main()
