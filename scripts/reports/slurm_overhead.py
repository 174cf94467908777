"""The report of scripts/slurm_overhead.sh: one sweep locally and through Slurm.

    tool.py slurm_overhead TMP N ELAPSED COMMIT
"""
import csv
import datetime
import sys


def main():
    tmp, n, elapsed, commit = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    t = {}
    for line in open(f"{tmp}/times"):
        p = line.split()
        t[p[0]] = (float(p[1]) / 1000.0, int(p[2]) if len(p) > 2 else None)

    def body(d):  # summary.csv without the step-time columns
        rows = list(csv.reader(open(f"{d}/summary.csv")))
        keep = [i for i, h in enumerate(rows[0]) if not h.endswith(("_step_median_ms", "_step_p95_ms"))]
        return [[r[i] for i in keep] for r in rows]

    local = t["local"][0]
    print("# What Slurm costs: one sweep locally and through slurm_sweep.sh (issue 26)\n")
    print(
        f"`scripts/slurm_overhead.sh`, run {datetime.date.today()} at commit {commit}, {elapsed} s in all, on this "
        "2-core "
        f"machine. The sweep: parking, default config, seeds 0-{n - 1} ({n} jobs, each one `run` of about 0.3 s). "
        "Local: "
        "`dropout_mpc sweep --jobs 2`. Slurm: `scripts/slurm_sweep.sh --chunk K --wait` on the single-node cluster of "
        "`tests/slurm/` (one node, 2 CPUs: 2 array tasks at once). Wall time of the whole command, emit and summarize "
        "included. The node runs 2 array tasks at once, so T tasks run in ceil(T / 2) waves; overhead per wave = "
        "(Slurm - local) / waves.\n"
    )
    print(
        "| backend | array tasks | waves | wall time [s] | overhead per wave [s] | summary.csv equals the local one "
        "(timing excepted) |"
    )
    print("|---|---|---|---|---|---|")
    print(f"| local, 2 workers | - | - | {local:.1f} | - | - |")
    for k in (1, 5, 20):
        w, tasks = t[f"slurm_{k}"]
        same = body(f"{tmp}/local") == body(f"{tmp}/slurm_{k}")
        waves = (tasks + 1) // 2
        print(
            f"| Slurm, chunk {k} | {tasks} | {waves} | {w:.1f} | {(w - local) / waves:.2f} | {'yes' if same else 'NO'} "
            "|"
        )
    print(
        "\nReading: the cost is Slurm's latency between one wave of tasks and the next (slurmctld starts pending "
        "array tasks on its next scheduling pass; this test cluster keeps Slurm's default scheduler parameters), a few "
        "seconds per wave, against 0.3 s per job. A chunk should hold minutes of work: the study, about 8,000 jobs of "
        "0.1-2 s in six sweeps, runs in about 160 tasks at `--chunk 50`. On a real cluster the queue wait comes on "
        "top and is not "
        "measured here."
    )


if __name__ == "__main__":
    main()
