"""What accuracy costs in time: synthesis knobs swept against seconds.

    python -m eval bench-synthesis [--n 4096] [--seeds 3] [--out eval/results/synthesis]
    python -m eval bench-synthesis --scaling [--sizes 4096 ... 1048576] [--seeds 3] [--quality-up-to N]
    python -m eval bench-synthesis --cutoff [--sizes 4096 16384] [--seeds 3]

Sweep: each configuration changes one knob of the paper's defaults (alpha, stuck window,
n_bins, smoothing, float32, iteration cap, the one-pass force lag, r_cut) or combines the
cheap ones. Per configuration: ``--seeds`` step-blue-noise sets of n points; wall seconds and
iterations (mean per set), final E, and nu_eff / Omega of the spectrum averaged over the sets
(as Table I does), nu_eff's error against the paper's 0.58. Timings are also given as a ratio to
the paper-defaults row measured in the same run (the machine is noisy). Each configuration's
result is a file under ``OUT/cells`` so an interrupted run resumes; tables are rewritten at the end.

Scaling (`eval.bench.bench_scaling`): each n and seed runs in a fresh subprocess, which reports
its wall and CPU time, peak resident memory and the quality of its set; the cell list without the
far field runs beside the default route as the baseline.

Cut-off: for each r_cut (units of d_hex) and the all-pairs baseline, ``--seeds`` step sets of the
fast profile: time, nu_eff, Omega, Heck et al.'s E over the full [0, 0.5] and the deviation of the
averaged radial spectrum from the all-pairs one.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bnsampler import analysis, kernels, spectra
from bnsampler.atomic import write_text
from bnsampler.synthesis import synthesize

from ..harness.machine import describe
from ..harness import commandline
from ..harness import fingerprint as fp

PAPER = dict(alpha=0.9, stuck_window=20, dtype="float64", exact_forces=False)
SWEEP: list[tuple[str, dict]] = [
    ("paper defaults", {}),
    ("alpha=0.8", dict(alpha=0.8)),
    ("alpha=0.7", dict(alpha=0.7)),
    ("alpha=0.95", dict(alpha=0.95)),
    ("window=10", dict(stuck_window=10)),
    ("window=5", dict(stuck_window=5)),
    ("n_bins=n/2", dict(n_bins="n/2")),
    ("n_bins=2n", dict(n_bins="2n")),
    ("smoothing=0", dict(smoothing=0.0)),
    ("smoothing=4", dict(smoothing=4.0)),
    ("smoothing=16", dict(smoothing=16.0)),
    ("float32", dict(dtype="float32")),
    ("exact forces", dict(exact_forces=True)),
    ("r_cut=6 (cell list)", dict(r_cut=6.0)),
    ("max_iterations=200", dict(max_iterations=200)),
    ("max_iterations=500", dict(max_iterations=500)),
    ("float32, window=5", dict(dtype="float32", stuck_window=5)),
    ("float32, window=5, alpha=0.8", dict(dtype="float32", stuck_window=5, alpha=0.8)),
    ("float32, window=10, alpha=0.8", dict(dtype="float32", stuck_window=10, alpha=0.8)),
]
PAPER_NU_EFF = 0.58
SCALING_SIZES = [4096, 16384, 65536, 262144, 1048576]


def _resolve(opts: dict, n: int) -> dict:
    out = dict(opts)
    if out.get("n_bins") == "n/2":
        out["n_bins"] = n // 2
    elif out.get("n_bins") == "2n":
        out["n_bins"] = 2 * n
    return out


def run_config(opts: dict, n: int, seeds: int) -> dict:
    target = spectra.StepSpectrum(1.0)
    sets, secs, its, energies = [], [], [], []
    for s in range(seeds):
        res = synthesize(target, n, seed=s, **{**PAPER, **_resolve(opts, n)})
        sets.append(res.points)
        secs.append(res.seconds)
        its.append(res.iterations)
        energies.append(res.energy)
    st = analysis.statistics(sets)
    return {"seconds": float(np.mean(secs)), "iterations": float(np.mean(its)),
            "energy": float(np.mean(energies)), "nu_eff": st["nu_eff"], "omega": st["omega"],
            "delta_min": st["delta_min"], "nu_eff_error": abs(st["nu_eff"] - PAPER_NU_EFF)}


def sweep(args) -> None:
    out = Path(args.out)
    cells = out / "cells"
    rows = []
    configs = SWEEP if not args.only else [c for c in SWEEP if c[0] in args.only]
    for label, opts in configs:
        cell = cells / (label.replace(" ", "_").replace(",", "").replace("/", "_") + f"-n{args.n}-s{args.seeds}.json")
        rec = None
        if cell.is_file():
            try:
                rec = json.loads(cell.read_text())
            except json.JSONDecodeError:
                rec = None  # a damaged cell is simply redone
        if rec is None:
            print(f"[bench] {label} ...", file=sys.stderr, flush=True)
            rec = {"label": label, "options": opts, **run_config(opts, args.n, args.seeds)}
            write_text(cell, json.dumps(rec))
        rows.append(rec)
        print(f"[bench] {label}: {rec['seconds']:.2f} s, {rec['iterations']:.0f} it, E={rec['energy']:.4f}, "
              f"nu_eff={rec['nu_eff']:.3f}, Omega={rec['omega']:.3f}", file=sys.stderr, flush=True)
    base = next((r for r in rows if r["label"] == "paper defaults"), rows[0])
    for r in rows:
        r["time_ratio"] = r["seconds"] / base["seconds"]
    stamp = {"scope": "synthesis", "sizes": [args.n], "deliberate": {"synthesis": "each row's options named in the table"}}
    cols = ["label", "seconds", "time_ratio", "iterations", "energy", "nu_eff", "nu_eff_error", "omega", "delta_min",
            fp.CSV_COLUMN]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    w.writerows([{**r, fp.CSV_COLUMN: fp.fingerprint(**stamp)} for r in rows])
    write_text(out / "synthesis_sweep.csv", buf.getvalue())
    md = [f"# Synthesis: accuracy against time (step blue noise, n = {args.n}, {args.seeds} sets per row)", "",
          f"Machine: {describe()}. Command: `python -m eval bench-synthesis --n {args.n} --seeds {args.seeds}`.",
          "Seconds are per set; `x paper` is the ratio to the paper-defaults row of the same run.",
          "nu_eff and Omega come from the spectrum averaged over the sets (Table I's method).", "",
          "| configuration | s/set | x paper | iterations | E | nu_eff | abs(nu_eff - 0.58) | Omega | delta_min |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['label']} | {r['seconds']:.2f} | {r['time_ratio']:.2f} | {r['iterations']:.0f} | "
                  f"{r['energy']:.4f} | {r['nu_eff']:.3f} | {r['nu_eff_error']:.3f} | {r['omega']:.3f} | {r['delta_min']:.3f} |")
    md += ["", "![final E, Omega and |nu_eff - 0.58| against seconds per set](synthesis_sweep.png)"]
    write_text(out / "synthesis_sweep.md", fp.stamp_markdown("\n".join(md), **stamp))
    _plot(rows, out / "synthesis_sweep.png", args.n)


def _plot(rows, path, n):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    from ..harness.imageio import save_figure
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for ax, key, lab in zip(axes, ["energy", "omega", "nu_eff_error"], ["final E", "Omega", "|nu_eff - 0.58|"]):
        for r in rows:
            ax.scatter(r["seconds"], r[key], s=18)
            ax.annotate(r["label"], (r["seconds"], r[key]), fontsize=6, xytext=(3, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("seconds per set (log)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    fig.suptitle(f"step blue noise, n = {n}: accuracy against time")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


CUTOFFS = [None, 12.0, 8.0, 6.0, 5.0, 4.0, 3.0]  # r_cut in d_hex; None = all pairs (the baseline)
SPEC_RANGE = 2.5  # the radial spectrum is compared on nu <= 2.5 nu_max (the step and its ringing)


def run_cutoff_cell(n: int, r_cut, seeds: int) -> dict:
    """``seeds`` fast-profile step sets at one cut-off: time, nu_eff, Omega, full-range RDF error, spectra."""
    from bnsampler import methods
    from bnsampler.synthesis import PROFILES
    target = spectra.StepSpectrum(1.0)
    load0 = os.getloadavg()
    sets, wall, cpu, its = [], [], [], []
    for s in range(seeds):
        c0 = time.process_time()
        res = synthesize(target, n, seed=s, profile="fast", r_cut=r_cut)
        cpu.append(time.process_time() - c0)
        wall.append(res.seconds)
        its.append(res.iterations)
        sets.append(res.points)
    st = analysis.statistics(sets)
    per_set = [analysis.radial_spectrum(p)[1] for p in sets]
    nu = analysis.radial_spectrum(sets[0])[0]
    return {"n": n, "r_cut": r_cut, "seeds": seeds, "seconds": float(np.mean(wall)), "cpu": float(np.mean(cpu)),
            "iterations": float(np.mean(its)), "nu_eff": st["nu_eff"], "omega": st["omega"],
            "delta_min": st["delta_min"],
            "rdf_error_full": float(np.mean([methods.rdf_error(p, target) for p in sets])),
            "load_before": list(load0), "load_after": list(os.getloadavg()),
            "profile": {k: v for k, v in PROFILES["fast"].items() if k in ("alpha", "stuck_window", "dtype")},
            "_nu": nu.tolist(), "_P": [P.tolist() for P in per_set]}


def cutoff(args) -> None:
    """Accuracy against time of the cut-off r_cut, against all pairs in the same run."""
    from .bench_scaling import read_record
    out = Path(args.out)
    cells = out / "cells"
    rows = []
    lab = lambda rc: "all pairs" if rc is None else f"{rc:g}"  # noqa: E731
    if not args.table_only:
        kernels.warm_up()
    for n in args.sizes:
        seeds = args.seeds
        for rc in args.r_cuts:
            cell = cells / f"cutoff-n{n}-r{rc}-s{seeds}.json"
            done = sorted(cells.glob(f"cutoff-n{n}-r{rc}-s*.json"))  # a finished cell of any seed count
            cell = cell if cell.is_file() or not done or args.redo else done[-1]
            rec = read_record(cell)
            if rec is None and args.table_only:
                continue
            if rec is None:
                print(f"[bench] cutoff n={n} r_cut={rc} ...", file=sys.stderr, flush=True)
                rec = run_cutoff_cell(n, rc, seeds)
                write_text(cell, json.dumps(rec))
            print(f"[bench] n={n} r_cut={rc}: {rec['seconds']:.2f} s, {rec['iterations']:.0f} it, "
                  f"nu_eff={rec['nu_eff']:.3f}, Omega={rec['omega']:.4f}, rdf_err={rec['rdf_error_full']:.4f}",
                  file=sys.stderr, flush=True)
            rows.append(rec)
    # spectrum deviation from the all-pairs sets of the same n, and the noise floor of that mean
    for n in args.sizes:
        grp = [r for r in rows if r["n"] == n]
        base = next((r for r in grp if r["r_cut"] is None), None)
        if base is None:
            rows = [r for r in rows if r["n"] != n]
            continue
        nu = np.array(base["_nu"])
        sel = (nu > 0) & (nu <= SPEC_RANGE * math.sqrt(n / math.pi))
        Pb = np.array(base["_P"])[:, sel]
        noise = float(np.sqrt(np.mean(2.0 * Pb.var(axis=0, ddof=1) / len(Pb)))) if len(Pb) > 1 else float("nan")
        for r in grp:
            P = np.array(r["_P"])[:, sel]
            om = [analysis.omega(nu, np.array(Ps), n) for Ps in r["_P"]]
            r["omega_set_mean"] = float(np.mean(om))
            r["omega_set_sd"] = float(np.std(om, ddof=1)) if len(om) > 1 else float("nan")
            r["spectrum_rms"] = float(np.sqrt(np.mean((P.mean(0) - Pb.mean(0)) ** 2)))
            r["spectrum_noise"] = noise
            r["time_ratio"] = r["seconds"] / base["seconds"]
            r["cpu_ratio"] = r["cpu"] / base["cpu"]
    md = [f"# Synthesis: cost against accuracy of the cut-off r_cut (step blue noise, fast profile)", "",
          f"Machine: this project's 2-core x86_64 machine ({describe()}), shared with other jobs "
          "(load averages before/after each row below). Command: "
          f"`python -m eval bench-synthesis --cutoff --sizes {' '.join(map(str, args.sizes))} --seeds {args.seeds}"
          + ("" if args.r_cuts == CUTOFFS else " --r-cuts " + " ".join(lab(x) if x else "all" for x in args.r_cuts))
          + ("" if args.table_name == "synthesis_cutoff" else f" --table-name {args.table_name}") + "`.",
          "r_cut in units of d_hex; forces, histogram and E on [0, r_cut d_hex] (cell list); "
          "`all pairs` is the baseline of the same run (r_cut = None, [0, 0.5]). Time ratios are against it "
          "(wall and CPU seconds per set). `RDF err` is Heck et al.'s E over the *full* [0, 0.5] "
          "(`bnsampler.methods.rdf_error`), nu_eff / Omega from the spectrum averaged over the sets, "
          "`Omega per set` the mean and standard deviation of the sets' own Omega (its seed spread), "
          f"`spec. dev.` the RMS difference of the averaged radial spectrum from the all-pairs one on "
          f"0 < nu <= {SPEC_RANGE} nu_max, against its noise floor (the RMS standard error of a difference "
          "of two such means, from the all-pairs sets' spread).", "",
          "| n | sets | r_cut | s/set | x all pairs (wall) | x all pairs (CPU) | iterations | nu_eff | Omega | Omega per set | RDF err [0,0.5] | spec. dev. | noise floor | load before/after |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['n']} | {r['seeds']} | {lab(r['r_cut'])} | {r['seconds']:.2f} | {r['time_ratio']:.3f} | {r['cpu_ratio']:.3f} | "
                  f"{r['iterations']:.0f} | {r['nu_eff']:.3f} | {r['omega']:.4f} | {r['omega_set_mean']:.4f} ± {r['omega_set_sd']:.4f} | "
                  f"{r['rdf_error_full']:.4f} | "
                  f"{r['spectrum_rms']:.4f} | {r['spectrum_noise']:.4f} | "
                  f"{r['load_before'][0]:.1f} / {r['load_after'][0]:.1f} |")
    stamp = {"scope": "synthesis", "sizes": args.sizes, "deliberate": {"synthesis": "the r_cut named per row"}}
    write_text(out / f"{args.table_name}.md", fp.stamp_markdown("\n".join(md), **stamp))
    buf = io.StringIO()
    cols = ["n", "r_cut", "seeds", "seconds", "cpu", "time_ratio", "cpu_ratio", "iterations", "nu_eff", "omega",
            "omega_set_mean", "omega_set_sd",
            "delta_min", "rdf_error_full", "spectrum_rms", "spectrum_noise", fp.CSV_COLUMN]
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    w.writerows([{**r, fp.CSV_COLUMN: fp.fingerprint(**stamp)} for r in rows])
    write_text(out / f"{args.table_name}.csv", buf.getvalue())


def scaling(args) -> None:
    """Time, memory and quality against n, each run in a fresh process (`eval.bench.bench_scaling`)."""
    from . import bench_scaling
    bench_scaling.run(args)


def startup(args) -> None:
    """Wall and CPU seconds in fresh processes: the interpreter, numba's import and first kernel
    call, `bnsampler patterns`, `generate step -n 4096` (with and without the cut-off)."""
    import tempfile
    first_call = ("import numpy as np; from bnsampler import kernels; "
                  "kernels.pair_histogram(np.random.default_rng(0).random((4096, 2)), 800, 0.2)")
    cmds = [("python (interpreter alone)", ["-c", "pass"]),
            ("python -c 'import numba'", ["-c", "import numba"]),
            ("python: first cell-list call (numba import, first load of cached kernels)", ["-c", first_call]),
            ("bnsampler patterns", ["-m", "bnsampler.cli", "patterns"]),
            ("bnsampler generate step -n 4096", ["-m", "bnsampler.cli", "generate", "step", "-n", "4096", "-q", "-o", "OUT"]),
            ("the same through cli.main(argv) in the caller's process (numba's BLAS probe kept: scipy.linalg imported)",
             ["-c", "import sys; from bnsampler import cli; sys.exit(cli.main(sys.argv[1:]))",
              "generate", "step", "-n", "4096", "-q", "-o", "OUT"]),
            ("the same with scipy.special imported first (its J1 was the RDF target's before bnsampler.hankel.bessel_j1)",
             ["-c", "import sys, scipy.special; from bnsampler import cli; sys.exit(cli.main(sys.argv[1:]))",
              "generate", "step", "-n", "4096", "-q", "-o", "OUT"]),
            ("bnsampler generate step -n 4096 --all-pairs (the paper's pairs, before the neutral cut-off)",
             ["-m", "bnsampler.cli", "generate", "step", "-n", "4096", "--all-pairs", "-q", "-o", "OUT"])]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, argv in cmds:
            argv = [a if a != "OUT" else str(Path(tmp) / "s.npz") for a in argv]
            walls, cpus = [], []
            for _ in range(args.seeds):
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run([sys.executable, *argv], check=True, capture_output=True)
                walls.append(time.perf_counter() - t0)
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpus.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
            stats = ""
            if "generate" in argv:  # the set it wrote: the same nu_eff and Omega whatever the start-up
                from bnsampler.analysis import statistics
                from bnsampler.pointset import load_points
                st = statistics(load_points(Path(tmp) / "s.npz")[0])
                stats = f"{st['nu_eff']:.3f} / {st['omega']:.4f}"
            rows.append((label, float(np.median(walls)), float(np.median(cpus)), stats, float(min(walls))))
            print(f"[bench] {label}: wall {rows[-1][1]:.2f} s, CPU {rows[-1][2]:.2f} s", file=sys.stderr, flush=True)
    load = os.getloadavg()[0]
    md = ["# CLI start-up and the 4096-point step set (fresh processes)", "",
          f"Machine: this project's 2-core x86_64 machine ({describe()}), shared: load average {load:.1f} at the end. "
          f"Command: `python -m eval bench-synthesis --startup --seeds {args.seeds}`. Median of {args.seeds} runs; "
          "CPU = user + system of the child, both threads; best = the fastest run's wall seconds.", "",
          "| command | wall s | best wall s | CPU s | set written: nu_eff / Omega |", "|---|---|---|---|---|"]
    md += [f"| `{label}` | {w:.2f} | {b:.2f} | {c:.2f} | {st or '–'} |" for label, w, c, st, b in rows]
    write_text(Path(args.out) / "startup.md", fp.stamp_markdown("\n".join(md), "synthesis", sizes=[4096]))


def build_parser() -> argparse.ArgumentParser:
    """The options of ``python -m eval bench-synthesis``."""
    ap = commandline.parser("bench-synthesis", __doc__, full=True)
    ap.add_argument("--n", type=int, default=4096,
                    help='points per set (default: %(default)s)')
    ap.add_argument("--seeds", type=int, default=3,
                    help='synthesis seeds per configuration (default: %(default)s)')
    ap.add_argument("--only", nargs="*", help="run only these configuration labels")
    ap.add_argument("--out", default="eval/results/synthesis",
                    help='output directory (default: %(default)s)')
    ap.add_argument("--scaling", action="store_true",
                    help='time and memory against the number of points (--sizes) instead of the knob sweep')
    ap.add_argument("--table-only", action="store_true", dest="table_only",
                    help="cutoff/scaling: write the tables from the finished cells only")
    ap.add_argument("--startup", action="store_true", help="CLI start-up and generate step -n 4096 (--seeds runs)")
    ap.add_argument("--redo", action="store_true", help="cutoff: ignore finished cells of other seed counts")
    ap.add_argument("--cutoff", action="store_true", help="accuracy against time of the cut-off r_cut (--sizes, --seeds)")
    ap.add_argument("--sizes", type=int, nargs="+", default=SCALING_SIZES,
                    help='scaling and cutoff: point counts (default: %(default)s)')
    ap.add_argument("--baseline-up-to", type=int, default=262144, dest="baseline_up_to",
                    help="scaling: also run the cell list alone (far_field None) at sizes up to this (0: none)")
    ap.add_argument("--cap", type=int, default=0,
                    help="scaling: the --cap-sizes run only their first CAP iterations (cost per iteration, memory)")
    ap.add_argument("--cap-sizes", type=int, nargs="*", default=[], dest="cap_sizes",
                    help="scaling: sizes run with --cap")
    ap.add_argument("--quality-up-to", type=int, default=262144, dest="quality_up_to",
                    help="scaling: nu_eff and Omega (all-pairs radial spectrum) at sizes up to this")
    ap.add_argument("--r-cuts", nargs="+", default=None, dest="r_cuts",
                    help="cutoff: the r_cut values (d_hex; 'all' = all pairs, the baseline; default all 12 8 6 5 4 3)")
    ap.add_argument("--table-name", default="synthesis_cutoff", dest="table_name",
                    help="cutoff: name of the .md/.csv table written under --out")
    return ap


def main(argv=None) -> None:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        args.r_cuts = CUTOFFS if args.r_cuts is None else [None if x == "all" else float(x) for x in args.r_cuts]
    except ValueError:
        ap.error(f"--r-cuts takes numbers (d_hex) or 'all', got {args.r_cuts}")
    if None not in args.r_cuts or any(x is not None and x <= 0 for x in args.r_cuts):
        ap.error("--r-cuts must include 'all' (the baseline) and positive cut-offs")
    if not re.fullmatch(r"[A-Za-z0-9_-]+", args.table_name):
        ap.error(f"--table-name must be letters, digits, '_' or '-', got {args.table_name!r}")
    if args.cutoff and args.sizes == SCALING_SIZES:
        args.sizes = [4096, 16384]
    (scaling if args.scaling else cutoff if args.cutoff else startup if args.startup else sweep)(args)


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "--child":
        _scaling_child(int(sys.argv[2]), json.loads(sys.argv[3]))
    else:
        main()
