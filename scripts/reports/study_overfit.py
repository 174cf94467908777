"""Issue 14's report: does the ensemble help? Reads the study's sweeps, writes the table and figures.

    /usr/bin/python3 scripts/tool.py study_overfit RUNS_DIR OUT_DIR [--elapsed SECONDS]

RUNS_DIR holds the sweeps of scripts/study_overfit.sh: lambda_0.7 (neural_mpc and dropout_mpc),
lambda_0.5 (dropout_mpc), oracle (oracle_mpc; it does not depend on the model), slsqp_budget
(budgeted SLSQP, the headline models) and own_warm (box_ddp with ensemble.warm_start = own, each
solve's own previous solution, instead of the default feedback warm start; lambda 0.7, some
models). Each is a sweep directory with summary.csv and the run directories <scenario>/<job>/<controller>/metrics.json.

Writes OUT_DIR/summary.csv (one row per solver x model x scenario x controller x lambda),
OUT_DIR/report.md and OUT_DIR/success.png, paired.png, per_goal.png. Definitions:
- reached: the run's reached_goal (within scenario.tolerance before scenario.max_time);
  success rates pooled over the goals and seeds of a model with the 95 % Wilson interval;
- time to goal: mean over the reached runs only; final error: the norm of (position, heading) error
  at the end of the run; path length, control effort: as in metrics.json; brackets: 95 %
  percentile-bootstrap interval over the runs (2000 resamples, seeded by the values);
- solver failures: solves with status failed or nonfinite (summary's solver_failures); unconverged:
  the share of solves that stopped at max_iter/budget (maxeval) or stalled (roundoff);
- paired difference Dropout - neural: per (scenario, seed), the same plant noise; the difference in
  the reached indicator, in the final error, and in the time to goal where both reached; bootstrap
  interval over the pairs; exact sign test on the pairs that differ (reached), Wilcoxon signed-rank
  (final error);
- calibration: every uncertainty.model the weights file supports, scored on the same steps of the
  Dropout MPC runs at lambda 0.7, pooled over steps;
- split votes: a voting step is split when the members with weight > 0 propose first speeds v of
  both signs (metrics.json split_votes).
"""
import argparse
import datetime
import subprocess
import csv
import math
import os
import sys

import numpy as np

import dropout_mpc.stats  # noqa: E402
from dropout_mpc.stats import bootstrap_mean, sign_test, wilson  # noqa: E402

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's

UNC_MODELS = ("epistemic", "predictive", "calibrated")
MODEL_ORDER = (
    "shipped",
    "paper",
    "scarce_01",
    "scarce_05",
    "scarce_20",
    "forward_only",
    "overtrained",
    "unbiased",
    "raw_theta",
)


def model_name(weights):
    base = os.path.basename(weights)[: -len(".json")] if weights.endswith(".json") else weights
    return "shipped" if base == "jackal_mlp" else base


def load_sweep(sweep_dir, solver, lam):
    """Runs of one sweep: dicts with the summary's metrics and the parts of metrics.json used here."""
    if not os.path.isdir(sweep_dir):
        sys.exit(f"tool.py study_overfit: {sweep_dir}: missing (did the sweep run?)")
    rows = rundir.sweep_rows(sweep_dir)  # summary.csv's rows, from the run directories
    runs = []
    near = {}  # scenario -> its start or goal heading lies within 0.3 rad of +-pi
    for r in rows:
        if r["scenario"] not in near:
            cfg = rundir.config(os.path.join(sweep_dir, r["scenario"], r["job"]))
            sc = cfg["scenario"]
            near[r["scenario"]] = any(
                abs(math.remainder(x[2], 2 * math.pi)) > math.pi - 0.3 for x in (sc["start"], sc["goal"])
            )
            fixed_model = model_name(cfg["model"]["weights"])
        # A sweep without a model axis ran the base config's model.
        model = model_name(r["model.weights"]) if "model.weights" in r else fixed_model
        for ctrl in ("neural_mpc", "dropout_mpc", "oracle_mpc"):
            if ctrl + "_reached" not in r or r[ctrl + "_reached"] == "":
                continue
            cdir = os.path.join(sweep_dir, r["scenario"], r["job"], ctrl)
            m = rundir.metrics(os.path.dirname(cdir), ctrl)
            by = m["solves"]["by_status"]
            total = max(1, m["solves"]["total"])
            g = lambda k: float(r[ctrl + "_" + k]) if r[ctrl + "_" + k] != "" else math.nan  # noqa: E731
            run = {
                "solver": solver,
                "model": "plant" if ctrl == "oracle_mpc" else model,
                "scenario": r["scenario"],
                "seed": int(r["seed"]),
                "controller": ctrl,
                "lambda": lam if ctrl == "dropout_mpc" else "",
                "reached": r[ctrl + "_reached"] in ("1", "true"),
                "time_to_goal": g("time_to_goal"),
                "final_error": g("final_error_norm"),
                "path_length": g("path_length"),
                "control_effort": g("control_effort"),
                "solver_failures": int(g("solver_failures")),
                "unconverged": (by["maxeval"] + by["roundoff"]) / total,
                "solves": m["solves"]["total"],
                "step_median_ms": g("step_median_ms"),
                "near_wrap": near[r["scenario"]],
                "dir": cdir,
            }
            if ctrl == "dropout_mpc":
                sv = m["split_votes"]
                run["split"] = (
                    sv["split_steps"],
                    sv["steps_with_voters"],
                    sv["applied_sign_as_nn"],
                    sv["ens_slower_than_every_voter"],
                )
                run["calibration"] = {
                    k: (
                        np.array(c["steps"], float),
                        np.array(c["coverage_1sigma"], float),
                        np.array(c["coverage_2sigma"], float),
                        np.array(c["mean_nll"], float),
                    )
                    for k, c in m["calibration_by_model"].items()
                }
            runs.append(run)
    if not runs:
        sys.exit(f"tool.py study_overfit: {sweep_dir}: no finished runs")
    return runs


def select(rs, **kw):
    """The runs whose fields equal kw."""
    return [r for r in rs if all(r[k] == v for k, v in kw.items())]


def cell(rs, model, ctrl, lam, **kw):
    """One model x controller x lambda ("" for neural and oracle MPC, whose runs have no lambda)."""
    return select(rs, model=model, controller=ctrl, **{"lambda": lam}, **kw)


def label(ctrl, lam):
    return {"neural_mpc": "neural", "oracle_mpc": "oracle"}.get(ctrl, f"dropout {lam}")


def fmt(x, p=3):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{p}f}"


def pval(x):
    return "-" if math.isnan(x) else f"{x:.3g}"


def ci(t, p=3):
    return f"{fmt(t[0], p)} [{fmt(t[1], p)}, {fmt(t[2], p)}]"


def rate(runs):
    k, n = sum(r["reached"] for r in runs), len(runs)
    lo, hi = wilson(k, n)
    return k, n, lo, hi


def rate_text(runs):
    k, n, lo, hi = rate(runs)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "-"


def pairs(a_runs, b_runs):
    """(a, b) runs of the same scenario and seed."""
    b = {(r["scenario"], r["seed"]): r for r in b_runs}
    return [(r, b[(r["scenario"], r["seed"])]) for r in a_runs if (r["scenario"], r["seed"]) in b]


def paired(a_runs, b_runs, rng):
    """Paired differences a - b: reached, final error, time to goal (both reached)."""
    from scipy.stats import wilcoxon

    ps = pairs(a_runs, b_runs)
    d_reach = [float(a["reached"]) - float(b["reached"]) for a, b in ps]
    wins, losses = sum(x > 0 for x in d_reach), sum(x < 0 for x in d_reach)
    d_err = [a["final_error"] - b["final_error"] for a, b in ps]
    d_ttg = [a["time_to_goal"] - b["time_to_goal"] for a, b in ps if a["reached"] and b["reached"]]
    nz = [x for x in d_err if x != 0.0]
    p_w = float(wilcoxon(nz).pvalue) if len(nz) >= 10 else math.nan
    # By goal: the seeds of one goal are far from independent (most goals are reached in all 20
    # seeds or in none), so the conservative unit is the goal: per-goal mean differences, a
    # cluster bootstrap over the goals and a sign test over them.
    by_goal = {}
    for (a, b), d in zip(ps, d_reach):
        by_goal.setdefault(a["scenario"], []).append(d)
    g = np.array([np.mean(v) for v in by_goal.values()])
    g_wins, g_losses = int((g > 0).sum()), int((g < 0).sum())
    return {
        "n": len(ps),
        "reach": bootstrap_mean(d_reach, rng),
        "wins": wins,
        "losses": losses,
        "p_sign": sign_test(wins, losses),
        "err": bootstrap_mean(d_err, rng),
        "p_wilcoxon": p_w,
        "ttg": bootstrap_mean(d_ttg, rng),
        "n_ttg": len(d_ttg),
        "goals": len(g),
        "reach_goal": bootstrap_mean(g, rng),
        "g_wins": g_wins,
        "g_losses": g_losses,
        "p_sign_goal": sign_test(g_wins, g_losses),
    }


def script_commit():
    """The commit that last changed this script or the package's statistics, marked when they have
    changes since."""
    here = os.path.dirname(os.path.realpath(__file__))
    # the package's statistics: its source, also through build/python's links
    files = [os.path.realpath(__file__), os.path.realpath(dropout_mpc.stats.__file__)]
    c = subprocess.run(
        ["git", "log", "-1", "--format=%h", "--"] + files, capture_output=True, text=True, cwd=here
    ).stdout.strip()
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--"] + files, cwd=here).returncode != 0
    return (c or "?") + (" + uncommitted changes" if dirty else "")


SUMMARY_COLS = [
    "model",
    "scenario",
    "controller",
    "lambda",
    "runs",
    "reached",
    "time_to_goal_mean",
    "final_error_mean",
    "solver",
    "reached_rate_lo",
    "reached_rate_hi",
    "path_length_mean",
    "control_effort_mean",
    "solver_failures",
    "unconverged_solve_share",
    "split_vote_share",
]


def summary_rows(runs, slsqp, own_warm, slsqp_conv):
    """summary.csv's rows: one per solver x model x scenario x controller x lambda."""
    out_rows = []
    groups = {}
    for r in runs + slsqp + own_warm + slsqp_conv:
        groups.setdefault((r["solver"], r["model"], r["scenario"], r["controller"], r["lambda"]), []).append(r)
    for (solver, model, scen, ctrl, lam), rs in groups.items():
        k, n, lo, hi = rate(rs)
        reached = [r["time_to_goal"] for r in rs if r["reached"]]
        split = [r["split"] for r in rs if "split" in r]
        out_rows.append(
            {
                "model": model,
                "scenario": scen,
                "controller": ctrl,
                "lambda": lam,
                "runs": n,
                "reached": k,
                "time_to_goal_mean": f"{np.mean(reached):.4f}" if reached else "",
                "final_error_mean": f"{np.mean([r['final_error'] for r in rs]):.5f}",
                "solver": solver,
                "reached_rate_lo": f"{lo:.4f}",
                "reached_rate_hi": f"{hi:.4f}",
                "path_length_mean": f"{np.mean([r['path_length'] for r in rs]):.4f}",
                "control_effort_mean": f"{np.mean([r['control_effort'] for r in rs]):.4f}",
                "solver_failures": sum(r["solver_failures"] for r in rs),
                "unconverged_solve_share": "{:.4f}".format(
                    np.average([r["unconverged"] for r in rs], weights=[r["solves"] for r in rs])
                ),
                "split_vote_share": f"{sum(s[0] for s in split) / max(1, sum(s[1] for s in split)):.4f}"
                if split
                else "",
            }
        )
    return out_rows


def intro_section(p, elapsed, commit, models, scenarios, seeds):
    """The title, provenance and design."""
    p("# Does the ensemble help? Dropout MPC against neural MPC over a model zoo (issue 14)\n")
    p(
        "Generated by `scripts/study_overfit.sh` (this file, `summary.csv` and the figures; the run directories "
        "under `runs/` are not committed)."
        + (f" The study took {elapsed / 60:.1f} min on this 2-core machine." if elapsed else "")
        + f" Sweeps run at commit {commit}; report written {datetime.date.today()} by the report scripts of "
        f"{script_commit()}.\n"
    )
    p(
        f"Design: {len(models)} models (`data/zoo/README.md`) x {len(scenarios)} goals (`configs/goal_set.json`) x "
        f"seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} paired plant-noise seeds: the same seed gives every controller "
        "the same noise sequence), controllers neural MPC, Dropout MPC (M = 10, the file's own dropout p) at "
        "lambda = 0.7 and 0.5, and oracle MPC (the plant's noise-free unicycle with slip; it does not depend on the "
        "model, so it is one row). Member NLPs converged by `box_ddp` (exact second order, issue 11), unblocked; "
        "`scenario.max_time` = 15 s for every goal, tolerance 0.05. Intervals: Wilson (rates), 95 % bootstrap "
        "over runs or pairs (means), each seeded by its own values. Success rates pool a model's goals and seeds "
        f"({len(scenarios) * len(seeds)} runs per cell).\n"
    )


def headline_section(p, runs, models, ctrls, oracle, scenarios, seeds, rng):
    """Success per model and controller, with the paired tests; returns them by (model, lambda)."""
    # Headline.
    p("## Headline: success rate per model and controller\n")
    p(f"Oracle MPC (no learning): {rate_text(oracle)}.\n")
    p(
        "Differences are Dropout - neural in the reached indicator, paired by goal and seed. Two readings: over the "
        f"{len(scenarios) * len(seeds)} pairs (bootstrap interval, sign test on the pairs that differ), and by goal "
        f"(the mean difference of each goal over its seeds; cluster-bootstrap interval over the {len(scenarios)} "
        "goals, "
        f"sign test over the goals that differ). Most goals are reached in all {len(seeds)} seeds or in none, so the "
        "seeds of a goal are not independent trials: the goal-level reading is the one that generalizes to other "
        "goals.\n"
    )
    p(
        "| model | neural | dropout 0.7 | dropout 0.5 | dropout 0.7 - neural: pairs [95 % CI], wins/losses, p | "
        "by goal [95 % CI], goals +/-, p | dropout 0.5 - neural: pairs | by goal |"
    )
    p("|---|---|---|---|---|---|---|---|")
    pair_stats = {}
    for m in models:
        nn = cell(runs, m, "neural_mpc", "")
        cells = [rate_text(cell(runs, m, c, l)) for c, l in ctrls]
        extra = []
        for lam in ("0.7", "0.5"):
            ps = paired(cell(runs, m, "dropout_mpc", lam), nn, rng)
            pair_stats[(m, lam)] = ps
            extra += [
                f"{ci(ps['reach'], 3)}, {ps['wins']}/{ps['losses']}, {ps['p_sign']:.3g}",
                f"{ci(ps['reach_goal'], 3)}, {ps['g_wins']}/{ps['g_losses']}, {ps['p_sign_goal']:.3g}",
            ]
        p(f"| {m} | " + " | ".join(cells + extra) + " |")
    p("")
    return pair_stats


def detail_section(p, runs, models, ctrls, rng):
    """Per model: outcome, effort and solver."""
    # Per model detail.
    p("## Per model: outcome, effort and solver\n")
    p(
        "Means with 95 % bootstrap intervals over the runs. Time to goal over the reached runs; final error, path "
        "length and control effort over all runs. Solver failures: solves with status failed/nonfinite (their "
        "member is left out of the vote); unconverged: the share of a run's solves stopped by the iteration cap or "
        "stalled (roundoff), averaged over the runs.\n"
    )
    p(
        "| model | controller | reached [Wilson] | time to goal, s | final error | path length, m | control effort | "
        "runs with solver failures [Wilson] | unconverged solves, per-run mean |"
    )
    p("|---|---|---|---|---|---|---|---|---|")
    for m in models + ["plant"]:
        for c, l in [("oracle_mpc", "")] if m == "plant" else ctrls:
            rs = cell(runs, m, c, l)
            if not rs:
                continue

            def boot(key, q, only=None, rs=rs):
                return ci(bootstrap_mean([r[key] for r in rs if only is None or r[only]], rng), q)

            nf = sum(r["solver_failures"] > 0 for r in rs)
            lo, hi = wilson(nf, len(rs))
            p(
                f"| {m} | {label(c, l)} | {rate_text(rs)} | {boot('time_to_goal', 2, 'reached')} | "
                f"{boot('final_error', 3)} | {boot('path_length', 2)} | {boot('control_effort', 2)} | "
                f"{nf}/{len(rs)} [{lo:.2f}, {hi:.2f}] ({sum(r['solver_failures'] for r in rs)} solves) | "
                f"{boot('unconverged', 4)} |"
            )
    p("")


def paired_section(p, models, pair_stats):
    """The paired differences Dropout - neural."""
    # Paired differences.
    p("## Paired differences Dropout - neural (same goal, same seed)\n")
    p("Negative final-error and time differences favour Dropout MPC; a positive reached difference favours it.\n")
    p(
        "| model | lambda | pairs | reached diff [95 % CI] | wins/losses | sign p | final error diff [95 % CI] | "
        "Wilcoxon p | time to goal diff, both reached [95 % CI] (pairs) |"
    )
    p("|---|---|---|---|---|---|---|---|---|")
    for m in models:
        for lam in ("0.7", "0.5"):
            s = pair_stats[(m, lam)]
            p(
                f"| {m} | {lam} | {s['n']} | {ci(s['reach'])} | {s['wins']}/{s['losses']} | {s['p_sign']:.3g} | "
                f"{ci(s['err'], 4)} | {pval(s['p_wilcoxon'])} | {ci(s['ttg'], 2)} ({s['n_ttg']}) |"
            )
    p("")


def goal_section(p, runs, models, ctrls, oracle, scenarios, seeds):
    """Reached per goal."""
    # Per goal.
    p(
        "## Reached per goal (neural / dropout 0.7 / dropout 0.5, of "
        f"{len(seeds)} seeds; oracle in the last column)\n"
    )
    p("| goal | " + " | ".join(models) + " | oracle |")
    p("|---|" + "---|" * (len(models) + 1))
    for sc in scenarios:
        cells = []
        for m in models:
            cells.append("/".join(str(sum(r["reached"] for r in cell(runs, m, c, l, scenario=sc))) for c, l in ctrls))
        p(f"| {sc} | " + " | ".join(cells) + f" | {sum(r['reached'] for r in select(oracle, scenario=sc))} |")
    p("")


def calibration_section(p, runs, models):
    """The reported uncertainty's calibration per model."""
    # Calibration.
    p("## Calibration of the reported uncertainty per model (Dropout MPC, lambda 0.7)\n")
    p(
        "Share of steps whose realized next state lies within 1 and 2 reported std of the members' mean "
        "(a calibrated Gaussian gives 0.683 and 0.954), and the mean Gaussian NLL, per component (x, y, theta), "
        "pooled over the steps of all runs. Each zoo model was calibrated by `scripts/zoo.sh` as the shipped one "
        "(residual on the rows of its training data it did not train on, scale on the calibration runs, "
        "seeds 100-104).\n"
    )
    p("| model | uncertainty.model | steps | within 1 std | within 2 std | mean NLL |")
    p("|---|---|---|---|---|---|")
    for m in models:
        rs = cell(runs, m, "dropout_mpc", "0.7")
        for um in UNC_MODELS:
            cs = [r["calibration"][um] for r in rs if um in r["calibration"]]
            if not cs:
                continue
            n = sum(c[0] for c in cs)
            agg = [sum(np.nan_to_num(c[i]) * c[0] for c in cs) / np.maximum(n, 1) for i in (1, 2, 3)]
            t = lambda v, q=2: ", ".join(f"{x:.{q}f}" for x in v)  # noqa: E731
            p(f"| {m} | {um} | {int(n[0])} | {t(agg[0])} | {t(agg[1])} | {t(agg[2])} |")
    p("")


def split_section(p, runs, models):
    """Split votes."""
    # Split votes.
    p("## Split votes\n")
    p(
        "A voting step is split when the members with weight > 0 propose first speeds of both signs: their average "
        "can be an input none of them proposed. Of those steps: how often the applied speed kept the sign of the full "
        "network's u_nn, and how often the applied |v| was below every voter's.\n"
    )
    p(
        "| model | lambda | voting steps | split | share [95 % Wilson] | applied v kept u_nn's sign | applied slower "
        "than every voter |"
    )
    p("|---|---|---|---|---|---|---|")
    for m in models:
        for lam in ("0.7", "0.5"):
            sp = [r["split"] for r in cell(runs, m, "dropout_mpc", lam)]
            k, n = sum(s[0] for s in sp), sum(s[1] for s in sp)
            lo, hi = wilson(k, n)
            same, slow = sum(s[2] for s in sp), sum(s[3] for s in sp)
            p(f"| {m} | {lam} | {n} | {k} | {k / max(1, n):.3f} [{lo:.3f}, {hi:.3f}] | " f"{same}/{k} | {slow}/{k} |")
    p("")


def solver_section(p, runs, slsqp, models, rng):
    """The headline again with budgeted SLSQP."""
    # Solver precision.
    p("## Does the solver's precision change the conclusion? (budgeted SLSQP, the default before issue 23)\n")
    p(
        "The headline rows again with `mpc.solver.method = slsqp`, 15 evaluations and tail blocking (SLSQP's "
        "own defaults, `mpc.solver.slsqp.*`; the shipped configs' default until issue 23), lambda 0.7, same goals and "
        "seeds.\n"
    )
    p(
        "| model | solver | neural | dropout 0.7 | dropout 0.7 - neural [95 % CI] | wins/losses, sign p | unconverged "
        "solves (dropout) |"
    )
    p("|---|---|---|---|---|---|---|")
    for m in [m for m in models if select(slsqp, model=m)]:
        for name, rs_all in (
            ("box_ddp (converged)", [r for r in runs if r["lambda"] in ("", "0.7")]),
            ("slsqp, budget 15", slsqp),
        ):
            nn = select(rs_all, model=m, controller="neural_mpc")
            dd = select(rs_all, model=m, controller="dropout_mpc")
            s = paired(dd, nn, rng)
            unconv = np.average([r["unconverged"] for r in dd], weights=[r["solves"] for r in dd])
            p(
                f"| {m} | {name} | {rate_text(nn)} | {rate_text(dd)} | {ci(s['reach'])} | "
                f"{s['wins']}/{s['losses']}, {s['p_sign']:.3g} | {unconv:.3f} |"
            )
    p("")


def warm_section(p, runs, own_warm, models, rng):
    """The headline again with the own warm start."""
    # Warm start.
    p("## Does the members' warm start change the conclusion? (box_ddp, own against feedback warm start)\n")
    p(
        "The rows above use the default warm start, `feedback`: every solve starts from the full network's previous "
        "solution, rolled out on its own network through that solution's feedback gains. Here the same converged "
        "NLPs, lambda 0.7, same goals and seeds, with `ensemble.warm_start = own`: every solve starts from its own "
        "previous solution (the default before issue 23). Both land in local minima of the same NLPs; they differ "
        "in which. Last two columns: feedback - own for each controller, paired by goal and seed, over the pairs "
        "and by goal.\n"
    )
    p(
        "| model | warm start | neural | dropout 0.7 | dropout 0.7 - neural: pairs [95 % CI], wins/losses, p | "
        "by goal [95 % CI], goals +/- | unconverged solves (dropout) | neural: feedback - own, pairs; by goal | "
        "dropout 0.7: feedback - own, pairs; by goal |"
    )
    p("|---|---|---|---|---|---|---|---|---|")
    for m in [m for m in models if select(own_warm, model=m)]:
        own = {c: cell(own_warm, m, c, l) for c, l in (("neural_mpc", ""), ("dropout_mpc", "0.7"))}
        fb = {c: cell(runs, m, c, l) for c, l in (("neural_mpc", ""), ("dropout_mpc", "0.7"))}
        for name, rs in (("own", own), ("feedback", fb)):
            s = paired(rs["dropout_mpc"], rs["neural_mpc"], rng)
            unconv = np.average(
                [r["unconverged"] for r in rs["dropout_mpc"]], weights=[r["solves"] for r in rs["dropout_mpc"]]
            )
            change = ["", ""]
            if name == "feedback":
                for i, c in enumerate(("neural_mpc", "dropout_mpc")):
                    d = paired(fb[c], own[c], rng)
                    change[i] = (
                        f"{ci(d['reach'])} ({d['wins']}/{d['losses']}); {ci(d['reach_goal'])} "
                        f"({d['g_wins']}/{d['g_losses']})"
                    )
            p(
                f"| {m} | {name} | {rate_text(rs['neural_mpc'])} | {rate_text(rs['dropout_mpc'])} | {ci(s['reach'])}, "
                f"{s['wins']}/{s['losses']}, {s['p_sign']:.3g} | {ci(s['reach_goal'])}, {s['g_wins']}/{s['g_losses']} "
                "| "
                f"{unconv:.3f} | {change[0]} | {change[1]} |"
            )
    p("")


def reading_section(p, models, pair_stats, oracle, scenarios, seeds):
    """What the numbers say."""
    # Factual reading (the interpretation is in the top-level README's headline).
    p("## What the numbers say\n")
    for lam in ("0.7", "0.5"):
        for key, unit in (
            ("reach", f"over the {len(scenarios) * len(seeds)} pairs"),
            ("reach_goal", "by goal (cluster bootstrap)"),
        ):
            b = [m for m in models if pair_stats[(m, lam)][key][1] > 0]
            wv = [m for m in models if pair_stats[(m, lam)][key][2] < 0]
            p(
                f"- lambda {lam}, {unit}: Dropout MPC reaches the goal more often than neural MPC (95 % interval "
                f"above 0) for {len(b)} of {len(models)} models{' (' + ', '.join(b) + ')' if b else ''}, less often "
                "for "
                f"{len(wv)}{' (' + ', '.join(wv) + ')' if wv else ''}; for the rest the interval contains 0."
            )
    p(f"- Oracle MPC: {rate_text(oracle)}; the gap from the oracle to each model is what learning costs.")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--elapsed", type=float, help="the study's wall time in seconds, for the report")
    ap.add_argument("--commit", help="the commit whose build ran the sweeps (default: git HEAD now)")
    a = ap.parse_args()
    rng = None  # every interval's resamples are seeded by its own values (stats.bootstrap_mean)
    commit = (
        a.commit
        or subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    )
    runs = (
        load_sweep(os.path.join(a.runs_dir, "lambda_0.7"), "box_ddp", "0.7")
        + load_sweep(os.path.join(a.runs_dir, "lambda_0.5"), "box_ddp", "0.5")
        + load_sweep(os.path.join(a.runs_dir, "oracle"), "box_ddp", "")
    )
    slsqp = load_sweep(os.path.join(a.runs_dir, "slsqp_budget"), "slsqp_budget15", "0.7")
    own_warm = load_sweep(os.path.join(a.runs_dir, "own_warm"), "box_ddp_own_warm", "0.7")
    slsqp_conv = load_sweep(os.path.join(a.runs_dir, "slsqp_converged"), "slsqp_converged", "")
    os.makedirs(a.out_dir, exist_ok=True)

    models = [m for m in MODEL_ORDER if select(runs, model=m)] + sorted(
        {r["model"] for r in runs if r["model"] not in MODEL_ORDER and r["model"] != "plant"}
    )
    scenarios = list(dict.fromkeys(r["scenario"] for r in runs))
    seeds = sorted({r["seed"] for r in runs})
    ctrls = [("neural_mpc", ""), ("dropout_mpc", "0.7"), ("dropout_mpc", "0.5")]
    oracle = select(runs, controller="oracle_mpc")

    # Everything is written under .tmp names and renamed at the end: a failed report leaves the
    # previous one whole rather than a mix of old and new files.
    tmp = lambda name: os.path.join(a.out_dir, "." + name + ".tmp")  # noqa: E731
    with open(tmp("summary.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY_COLS, lineterminator="\n")
        w.writeheader()
        w.writerows(summary_rows(runs, slsqp, own_warm, slsqp_conv))

    L = []
    p = L.append
    intro_section(p, a.elapsed, commit, models, scenarios, seeds)
    pair_stats = headline_section(p, runs, models, ctrls, oracle, scenarios, seeds, rng)
    detail_section(p, runs, models, ctrls, rng)
    paired_section(p, models, pair_stats)
    goal_section(p, runs, models, ctrls, oracle, scenarios, seeds)
    calibration_section(p, runs, models)
    split_section(p, runs, models)
    solver_section(p, runs, slsqp, models, rng)
    warm_section(p, runs, own_warm, models, rng)
    wrap_section(p, runs, seeds, rng)
    minimum_section(p, runs, slsqp_conv, rng)
    reading_section(p, models, pair_stats, oracle, scenarios, seeds)
    with open(tmp("report.md"), "w") as f:
        f.write("\n".join(L) + "\n")

    figures(runs, models, ctrls, oracle, pair_stats, scenarios, tmp)
    for name in ("summary.csv", "report.md", "success.png", "paired.png", "per_goal.png"):
        os.replace(tmp(name), os.path.join(a.out_dir, name))
    print("\n".join(L))


def nn_costs(run_dir):
    """The full network's solve cost per step (solves.csv, member nn)."""
    with open(os.path.join(run_dir, rundir.SOLVES)) as f:
        return [float(r["cost"]) for r in csv.DictReader(f) if r["member"] == "nn"]


def wrap_section(p, runs, seeds, rng):
    """The former shipped model (raw heading input) against the shipped one, near the wrap and elsewhere."""
    if not select(runs, model="raw_theta"):
        return
    p("## What the wrap cost: the raw heading input against the body-frame map\n")
    p(
        "`raw_theta` is the former shipped model, bit for bit: inputs (x, y, theta, v, omega), theta wrapped to "
        "(-pi, pi], world-frame outputs. `shipped` is the same recipe (one hidden layer of 30 sigmoid units, MC "
        "dropout 0.2, the same data) through the body-frame map, continuous at every heading "
        "(`results/heading_inputs/report.md`). Near the wrap: the goals whose start or goal heading lies within "
        "0.3 rad of +-pi. Unconverged: the share of member solves stopped by the iteration cap or stalled, pooled "
        "over the runs' solves. Step: the median over runs of each run's median step time (2 sweep jobs on 2 cores, "
        "so the times are comparable within this table only). Last column: shipped - raw_theta in the reached "
        "indicator, paired by goal and seed.\n"
    )
    p(
        "| controller | goals | goals (n) | raw_theta reached | shipped reached | raw_theta unconverged | "
        "shipped unconverged | raw_theta step [ms] | shipped step [ms] | shipped - raw_theta [95 % CI], wins/losses |"
    )
    p("|---|---|---|---|---|---|---|---|---|---|")
    for ctrl, lam in (("neural_mpc", ""), ("dropout_mpc", "0.7")):
        ratios = {}
        for where, flag in (("near the wrap", True), ("elsewhere", False)):
            raw = cell(runs, "raw_theta", ctrl, lam, near_wrap=flag)
            new = cell(runs, "shipped", ctrl, lam, near_wrap=flag)
            if not raw:
                continue

            def unc(rs):
                return sum(r["unconverged"] * r["solves"] for r in rs) / max(1, sum(r["solves"] for r in rs))

            def step(rs):
                return float(np.median([r["step_median_ms"] for r in rs]))

            ratios[flag] = (unc(raw), unc(new), step(raw), step(new))
            d = paired(new, raw, rng)
            p(
                f"| {label(ctrl, lam)} | {where} | {len({r['scenario'] for r in raw})} | {rate_text(raw)} | "
                f"{rate_text(new)} | {unc(raw):.4f} | {unc(new):.4f} | {step(raw):.2f} | {step(new):.2f} | "
                f"{ci(d['reach'])}, {d['wins']}/{d['losses']} |"
            )
        if True in ratios and False in ratios:
            q = lambda a, b: f"{a / b:.2f}" if b > 0 else ("-" if a == 0 else "inf")  # noqa: E731
            p(
                f"| {label(ctrl, lam)} | near / elsewhere | | | | {q(ratios[True][0], ratios[False][0])}x | "
                f"{q(ratios[True][1], ratios[False][1])}x | {q(ratios[True][2], ratios[False][2])}x | "
                f"{q(ratios[True][3], ratios[False][3])}x | |"
            )
    p("")


def minimum_section(p, runs, conv, rng):
    """Converged SLSQP against converged box_ddp, neural MPC on the shipped model, per goal."""
    if not conv:
        return
    ddp = cell(runs, "shipped", "neural_mpc", "")
    sq = cell(conv, "shipped", "neural_mpc", "")
    p("## Which solver, which minimum: converged SLSQP against converged box_ddp\n")
    p(
        "Neural MPC on the shipped model, the same goals and seeds, its NLP solved by converged SLSQP "
        "(`mpc.solver.method = slsqp`, unblocked, up to 1000 evaluations) and by converged `box_ddp` (the default). "
        "Neural MPC only: one solve per step, where the Dropout MPC ensemble with converged SLSQP would take hours. "
        "Step 0 is the same NLP in every seed of a goal (the noise enters after it). Its cost with each solver, "
        "and whether the two minima agree (relative difference <= 1e-6), show which minimum each found at the start. "
        "Where the runs of one seed differ in success, the last columns give the first step at which the two "
        "solves' costs differ by more than 1e-4 (relative; up to it the runs are the same run) and both costs there "
        "(the median over those seeds).\n"
    )
    p(
        "| goal | SLSQP reached | box_ddp reached | step-0 cost SLSQP | step-0 cost box_ddp | same minimum at step 0? "
        "| "
        "seeds that differ | first differing step (median) | cost there: SLSQP / box_ddp (median) |"
    )
    p("|---|---|---|---|---|---|---|---|---|")
    same_goals = 0
    goals = list(dict.fromkeys(r["scenario"] for r in ddp))
    for goal in goals:
        a = {r["seed"]: r for r in select(sq, scenario=goal)}
        b = {r["seed"]: r for r in select(ddp, scenario=goal)}
        seeds = sorted(set(a) & set(b))
        ca, cb = nn_costs(a[seeds[0]]["dir"]), nn_costs(b[seeds[0]]["dir"])
        same = abs(ca[0] - cb[0]) <= 1e-6 * max(abs(ca[0]), abs(cb[0]), 1e-12)
        same_goals += same
        differ = [s for s in seeds if a[s]["reached"] != b[s]["reached"]]
        first, cost_a, cost_b = [], [], []
        for s in differ:
            xa, xb = nn_costs(a[s]["dir"]), nn_costs(b[s]["dir"])
            for k in range(min(len(xa), len(xb))):
                if abs(xa[k] - xb[k]) > 1e-4 * max(abs(xa[k]), abs(xb[k]), 1e-12):
                    first.append(k)
                    cost_a.append(xa[k])
                    cost_b.append(xb[k])
                    break
        ka, kb = sum(a[s]["reached"] for s in seeds), sum(b[s]["reached"] for s in seeds)
        tail = f"{int(np.median(first))} | {np.median(cost_a):.4g} / {np.median(cost_b):.4g}" if first else "- | -"
        lower = "SLSQP" if ca[0] < cb[0] else "box_ddp"
        rel = abs(ca[0] - cb[0]) / max(abs(ca[0]), abs(cb[0]))
        p(
            f"| {goal} | {ka}/{len(seeds)} | {kb}/{len(seeds)} | {ca[0]:.6g} | {cb[0]:.6g} | "
            f"{'yes' if same else f'no: {lower} lower by {100 * rel:.2g} %'} | {len(differ)} | {tail} |"
        )
    d = paired(sq, ddp, rng)
    p("")
    p(
        f"Over all goals: SLSQP {rate_text(sq)}, box_ddp {rate_text(ddp)}; SLSQP - box_ddp {ci(d['reach'])} over the "
        f"pairs ({d['wins']}/{d['losses']}), {ci(d['reach_goal'])} by goal. The two solvers find the same step-0 "
        f"minimum at {same_goals} of {len(goals)} goals.\n"
    )


def figures(runs, models, ctrls, oracle, pair_stats, scenarios, path):
    """The three figures, each written to path(name)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Success rate per model and controller with Wilson intervals.
    fig, ax = plt.subplots(figsize=(9, 4))
    x = np.arange(len(models))
    for i, (c, l) in enumerate(ctrls):
        vals = [rate(cell(runs, m, c, l)) for m in models]
        y = np.array([k / n for k, n, _, _ in vals])
        err = np.clip(np.array([[y[j] - v[2], v[3] - y[j]] for j, v in enumerate(vals)]).T, 0, None)
        ax.errorbar(x + (i - 1) * 0.2, y, yerr=err, fmt="o", capsize=3, label=label(c, l))
    k, n, lo, hi = rate(oracle)
    ax.axhspan(lo, hi, color="0.85", label=f"oracle {k / n:.2f} [{lo:.2f}, {hi:.2f}]")
    ax.set_xticks(x, models, rotation=20)
    ax.set_ylabel("success rate (95 % Wilson)")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title(f"reached within 15 s, {len(scenarios)} goals x 20 seeds per point")
    fig.tight_layout()
    fig.savefig(path("success.png"), dpi=120, format="png")
    plt.close(fig)

    # Paired differences per model.
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for i, lam in enumerate(("0.7", "0.5")):
        for ax, key, name in (
            (axs[0], "reach", "reached: dropout - neural"),
            (axs[1], "err", "final error: dropout - neural"),
        ):
            s = [pair_stats[(m, lam)][key] for m in models]
            y = np.array([v[0] for v in s])
            err = np.clip(np.nan_to_num(np.array([[v[0] - v[1], v[2] - v[0]] for v in s]).T), 0, None)
            ax.errorbar(x + (i - 0.5) * 0.25, y, yerr=err, fmt="o", capsize=3, label=f"lambda {lam}")
            ax.axhline(0, color="k", lw=0.8)
            ax.set_xticks(x, models, rotation=30)
            ax.set_title(name + " (paired, 95 % bootstrap)")
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path("paired.png"), dpi=120, format="png")
    plt.close(fig)

    # Per goal: reached difference dropout 0.7 - neural.
    d = np.array(
        [
            [
                sum(r["reached"] for r in cell(runs, m, "dropout_mpc", "0.7", scenario=sc))
                - sum(r["reached"] for r in cell(runs, m, "neural_mpc", "", scenario=sc))
                for m in models
            ]
            for sc in scenarios
        ],
        float,
    )
    fig, ax = plt.subplots(figsize=(8, 6))
    lim = max(1.0, np.abs(d).max())
    im = ax.imshow(d, cmap="RdBu", vmin=-lim, vmax=lim, aspect="auto")
    for (i, j), v in np.ndenumerate(d):
        ax.text(j, i, f"{int(v):+d}", ha="center", va="center", fontsize=7)
    ax.set_xticks(np.arange(len(models)), models, rotation=30)
    ax.set_yticks(np.arange(len(scenarios)), scenarios)
    fig.colorbar(im, label="runs reached: dropout 0.7 - neural (of 20 seeds)")
    fig.tight_layout()
    fig.savefig(path("per_goal.png"), dpi=120, format="png")
    plt.close(fig)


if __name__ == "__main__":
    main()
