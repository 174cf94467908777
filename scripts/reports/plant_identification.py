"""scripts/plant_identification.sh's helper: the log's pieces, and the report of fit-plant on them.

    tool.py plant_identification split LOG DIR "LENGTHS" PIECES
    tool.py plant_identification report OUT STAMP_LINE
"""
import csv
import glob
import json
import os
import sys

SESSION_GAP = 150.0  # [s], as the Warthog recipes' `dataset --session-gap`


def read_log(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def write_rows(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def split(log, out, lengths, pieces):
    """Each session alone (session_K.csv), and `pieces` contiguous pieces of each length [s] of
    driving, evenly spaced over the log's driving time (piece_Ls_K.csv)."""
    header, rows = read_log(log)
    t = [float(r[0]) for r in rows]
    start, k = 0, 0
    for i in range(1, len(rows) + 1):
        if i == len(rows) or t[i] - t[i - 1] > SESSION_GAP:
            write_rows(os.path.join(out, f"session_{k}.csv"), header, rows[start:i])
            start, k = i, k + 1
    # Pieces by driving time: steps longer than a second (gaps between sessions, pauses) count 0.
    drive = [0.0]
    for i in range(1, len(t)):
        drive.append(drive[-1] + (t[i] - t[i - 1] if t[i] - t[i - 1] <= 1.0 else 0.0))
    with open(os.path.join(out, "driving.json"), "w") as f:
        json.dump({"log": log, "driving_s": drive[-1]}, f)
    for length in lengths:
        for p in range(pieces):
            d0 = (drive[-1] - length) * p / max(1, pieces - 1)
            piece = [r for r, d in zip(rows, drive) if d0 <= d < d0 + length]
            write_rows(os.path.join(out, f"piece_{int(length):04d}s_{p}.csv"), header, piece)


def fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def iv(i, unit=""):
    """'1.12 s [0.46, 4.88]', with a mark when not identified."""
    mark = "" if i["identified"] else " ✗"
    return f"{fmt(i['estimate'])}{unit} [{fmt(i['lo'])}, {fmt(i['hi'])}]{mark}"


def load(out):
    fits = {}
    for path in sorted(glob.glob(os.path.join(out, "fits", "*.txt"))):
        name = os.path.basename(path)[:-4]
        rep = os.path.join(out, "fits", name + ".json")
        with open(path) as f:
            text = f.read()
        refused = text.rstrip().endswith("refused")
        fits[name] = None if refused or not os.path.exists(rep) else json.load(open(rep))
        if refused:
            fits[name] = {
                "refusal": next((line for line in text.splitlines() if line.startswith("error")), text.splitlines()[0])
            }
    return fits


def oracle(out, name):
    """'10/10, 9/10': the oracle's goals reached on the written plant, parking then point goal."""
    cells = []
    for sc in ("warthog_parking", "warthog_point_goal"):
        runs = sorted(glob.glob(os.path.join(out, "oracle", name, sc, "seed=*", "summary.json")))
        ok = sum(json.load(open(p))["controllers"]["oracle_mpc"]["reached_goal"] for p in runs)
        cells.append(f"{ok}/{len(runs)}")
    return ", ".join(cells)


def row(name, r, out):
    if "refusal" in r:
        return f"| {name} | refused: {r['refusal'][:160]} |||||||||||"
    lag, rep = r["lag"], {s["plant"]: s for s in r["replay"]}

    def heading(name):
        s = rep.get(name)
        if not s:
            return "–"
        ratio = s["heading_ratio_3s"]
        return fmt(s["heading_rms"][1]) + ("" if ratio is None else f" ({iv(ratio)})")

    return (
        f"| {name} | {r['rows']} / {r['segments']} | {iv(r['slip_omega'])} | {iv(r['bias']['omega_bias'], ' rad/s')} | "
        f"{iv(lag['time_constant'][0], ' s')} | {iv(lag['time_constant'][1], ' s')} | {iv(lag['delay'], ' s')} | "
        f"{heading('slip')} | {heading('bias')} | {heading('lag')} | {r['written']['form']} | {oracle(out, name)} |"
    )


HEAD = (
    "| log | rows / segments | slip_omega | omega_bias | tau v | tau omega | delay | 3 s heading RMS [rad]: slip | "
    "bias (over slip) | lag (over slip) | written | oracle reached (parking, point goal) |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def report(out, stamp):
    fits = load(out)
    print("# What fit-plant can stand behind on the shipped logs\n")
    print(stamp + "\n")
    print("Each fit is `fit-plant --log LOG --report` with its defaults: intervals are 5-95 % of 200 draws of the")
    print("log's segments with replacement; ✗ marks a parameter that is not identified (its interval is wider")
    print("than its estimate, or than one log step for a time or 0.05 for a gain where the estimate is smaller;")
    print("the lag's parameters also when its rows lie in fewer than 10 segments or more than 5 % of the draws")
    print("fit no lag). The replay errors are RMS over windows started every whole second on segments held out")
    print("from the fit (5 folds by segment), noise off; the ratio's interval resamples segments. The whole")
    print("Warthog log's replays are drawn in `replay_warthog.png` beside this report (not committed). The")
    print("oracle column: the oracle, whose model is the written plant, on `configs/warthog_parking.json` and")
    print("`configs/warthog_point_goal.json` with `--plant` the written fragment, each seed a run.\n")
    print("## Whole logs\n")
    print(HEAD)
    for name in ("whole_warthog", "whole_husky"):
        if name in fits:
            print(row(name, fits[name], out))
    whole = fits.get("whole_warthog")
    print("\n## Each Warthog session alone\n")
    print(HEAD)
    inside = []
    for name in sorted(n for n in fits if n.startswith("session_")):
        r = fits[name]
        print(row(name, r, out))
        if whole and "refusal" not in r and r["written"]["form"] == "lag":
            for c in range(2):
                tc, w = r["lag"]["time_constant"][c]["estimate"], whole["lag"]["time_constant"][c]
                inside.append(w["lo"] <= tc <= w["hi"])
    written = [
        n for n in fits if n.startswith("session_") and "refusal" not in fits[n] and fits[n]["written"]["form"] == "lag"
    ]
    print(
        f"\nSessions whose written plant has a lag: {len(written)}; of their time constants, "
        f"{sum(inside)} of {len(inside)} lie inside the whole log's interval. The others write the slip plant, "
        "and say why.\n"
    )
    print("## How much log it takes (contiguous pieces of the Warthog log)\n")
    drive_path = os.path.join(out, "logs", "driving.json")
    if os.path.exists(drive_path):
        with open(drive_path) as f:
            drive = json.load(f)
        short = (
            " so there is no 10-minute piece: the whole log's row above is the longest"
            if drive["driving_s"] < 600
            else ""
        )
        print(
            f"`{drive['log']}` holds {drive['driving_s'] / 60:.1f} min of driving (steps over 1 s count 0),{short}.\n"
        )
    print(HEAD)
    for name in sorted(n for n in fits if n.startswith("piece_")):
        print(row(name, fits[name], out))
    pieces = [fits[n] for n in fits if n.startswith("piece_")]
    refused = sum("refusal" in r for r in pieces)
    lag_id = sum("refusal" not in r and r["lag"]["identified"] for r in list(fits.values()))
    print(
        f"\n{refused} of {len(pieces)} pieces are refused (each names what is missing); the lag is identified "
        f"on {lag_id} of the {len(fits)} logs fitted above."
    )
    biased = [
        (n, r["bias"]["omega_bias"])
        for n, r in sorted(fits.items())
        if "refusal" not in r and r["written"]["form"] == "bias"
    ]
    print(
        "Logs that write the bias plant: "
        + (", ".join(f"{n} (omega_bias {iv(b, ' rad/s')})" for n, b in biased) or "none")
        + ".\n"
    )
    lag_against_line(out)


def lag_against_line(out):
    """fit-plant's lag (3 s and one-step rollouts) beside evaluate's lag line, per log, per channel."""
    print("## fit-plant's lag against evaluate's lag line\n")
    print("fit-plant's lag (`--lag-horizon 3`, the default, and `0.1`, one log step) on the whole log, and")
    print("`evaluate`'s lag line on the training split of the log's velocity-state dataset (`dataset")
    print("--previous-rates`, `configs/train_<robot>_velocity.json`'s split). The line is the previous")
    print("measured rate and the command over one step, with no delay and no term for the command before;")
    print("its time constant is -T / ln(pole), T the median step, its interval over blocks of its rows.\n")
    print("| log | channel | fit-plant, 3 s rollouts | fit-plant, one-step rollouts | lag line | intervals overlap |")
    print("|---|---|---|---|---|---|")
    heading = []
    for robot in ("warthog", "husky"):
        paths = [os.path.join(out, "lag", f"{robot}.{k}.json") for k in ("h3", "h0.1", "ev")]
        if not all(os.path.exists(p) for p in paths):
            continue
        h3, h1, ev = (json.load(open(p)) for p in paths)
        line = ev["lag_line"]["time_constant"]
        for c, ch in enumerate(("v", "omega")):
            a, b = h3["lag"]["time_constant"][c], h1["lag"]["time_constant"][c]
            lo, hi = line["lo"][c], line["hi"][c]
            overlap = "yes" if a["lo"] <= hi and lo <= a["hi"] else "no"
            print(
                f"| {robot} | {ch} | {iv(a, ' s')}, delay {fmt(h3['lag']['delay']['estimate'])} s | "
                f"{iv(b, ' s')}, delay {fmt(h1['lag']['delay']['estimate'])} s | "
                f"{fmt(line['estimate'][c])} s [{fmt(lo)}, {fmt(hi)}] ({ev['lag_line']['n_fit']} rows) | {overlap} |"
            )
            if ch == "omega" and line["estimate"][c] > 0:
                heading.append(f"{robot} {a['estimate'] / line['estimate'][c]:.1f}x")
    print(f"\nfit-plant's heading time constant over the line's: {', '.join(heading)}.")
    print("On a simulated first-order lag with no delay the line's time constants lie above the truth, beyond")
    print("their intervals, where fit-plant's cover it (test `PlantIdentification.FitPlantsLagCovers...`): the")
    print("line is a one-step predictor of the form a velocity-state network sees, not an estimate of the lag,")
    print("and the two are not expected to agree.\n")


def main():
    if len(sys.argv) < 2 or sys.argv[1] not in ("split", "report"):
        sys.exit(__doc__.strip())
    if sys.argv[1] == "split":
        split(sys.argv[2], sys.argv[3], [float(x) for x in sys.argv[4].split()], int(sys.argv[5]))
    else:
        report(sys.argv[2], sys.argv[3])


if __name__ == "__main__":
    main()
