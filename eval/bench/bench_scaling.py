"""Synthesis against n: time, memory and quality of the default route (`python -m eval bench-synthesis --scaling`).

Each (n, configuration, seed) runs in a fresh subprocess that synthesizes one step set (fast
profile) and reports wall and CPU seconds, peak RSS, the route and, of the set it made: the mean
periodogram power below nu0 / 2 (finufft, any n) and, up to ``--quality-up-to`` points, nu_eff and
Omega of its radial spectrum (`bnsampler.analysis`, all pairs: O(n^2)). Configurations: the
default route, and the cell list alone at the same r_cut (``far_field=None``), the baseline of the
same run. Each finished run is a file under ``OUT/cells``, so an interrupted run resumes; a cell
records the digest of the synthesis route at its n (`route_digest`) and of the synthesis code
(`code_digest`, blind to comments and docstrings) and runs again once either differs (``--table-only`` keeps such a cell and says so).
"""
from __future__ import annotations

import ast
import functools
import hashlib
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from bnsampler import analysis, spectra
from bnsampler.atomic import write_text
from bnsampler.methods.common import ALL_PAIRS_UP_TO, FAR_R_CUT
from bnsampler.synthesis import synthesize
from bnsampler.units import nu_hex, nu_max

from ..harness import fingerprint as fp
from ..harness.machine import describe

BASELINE = {"far_field": None, "r_cut": FAR_R_CUT}


def low_power(points: np.ndarray, nu0: float) -> float:
    """Mean periodogram power over the integer frequencies ``0 < |k| < nu0 / 2``."""
    K = max(1, int(math.floor(0.5 * nu0)))
    P = analysis.periodogram(points, size=2 * K + 1, method="nufft")
    k = np.arange(-K, K + 1)
    kk = np.hypot(k[:, None], k[None, :])
    return float(P[(kk > 0) & (kk < 0.5 * nu0)].mean())


#: the bands (units of nu_hex) over which `omega_bands` splits Omega's integral
OMEGA_BANDS = (0.0, 3.0, 6.0, 11.2)


def omega_bands(nu: np.ndarray, P: np.ndarray, n: int) -> list[float]:
    """The shares of Omega's integral ``int (P - 1)^2 nu dnu`` over its ring ``[nu0, nu0 + 10 nu_hex]``
    that fall in the bands of `OMEGA_BANDS` (units of nu_hex; they sum to 1).

    >>> nu = np.linspace(0.0, 2000.0, 20001)
    >>> P = np.where(nu < 150.0, 0.0, 1.0 + 0.01 * (nu > 300.0))  # nu_hex = 32: deviations from 9.4 nu_hex on
    >>> [round(x, 2) for x in omega_bands(nu, P, 4096)]
    [0.0, 0.0, 1.0]
    """
    vh = nu_hex(n)
    hit = np.flatnonzero(np.maximum.accumulate(P) >= 0.98)
    nu0 = float(nu[hit[0]]) if hit.size else 0.0
    w = (P - 1.0) ** 2 * nu * ((nu >= nu0) & (nu <= nu0 + 10.0 * vh))
    parts = [float(w[(nu >= a * vh) & (nu < b * vh)].sum()) for a, b in zip(OMEGA_BANDS[:-1], OMEGA_BANDS[1:])]
    total = sum(parts)
    return [x / total if total > 0 else 0.0 for x in parts]


def route_digest(n: int) -> str:
    """The fingerprint of the fast profile's route at ``n`` points (`eval.harness.fingerprint`)."""
    return fp.current("synthesis", sizes=(n,))[f"synthesis@{n}"]


#: the sources whose text shapes a synthesized set (relative to the package folder)
CODE = ("synthesis.py", "methods/*.py", "kernels.py", "rdf.py", "hankel.py", "units.py", "pointset.py", "spectra/*.py")


def code_text(source: str) -> str:
    """The code of a Python source without its comments and docstrings (its syntax tree, dumped).

    >>> code_text("x = 1  # one") == code_text("'Doc.'\\nx = 1")
    True
    >>> code_text("x = 1") == code_text("x = 2")
    False
    """
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:]  # only hashed, never compiled
    return ast.dump(tree)


@functools.lru_cache(maxsize=None)
def code_digest() -> str:
    """A digest of the synthesis code (`CODE`, comments and docstrings left out): a cell made by
    other code is redone. Read once per process (the sources do not change under a run)."""
    root = Path(synthesize.__code__.co_filename).resolve().parent
    h = hashlib.sha256()
    for path in sorted({p for pattern in CODE for p in root.glob(pattern)}):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + code_text(path.read_text(encoding="utf-8")).encode())
    return h.hexdigest()[:10]


def child(n: int, opts: dict, seed: int, quality_up_to: int) -> None:
    """One synthesis in this process; prints one JSON line."""
    t0, c0 = time.perf_counter(), time.process_time()
    res = synthesize(spectra.StepSpectrum(1.0), n, seed=seed, profile="fast", **opts)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB on Linux
    rec = {"n": n, "options": opts, "seed": seed, "seconds": wall, "cpu": cpu, "iterations": res.iterations,
           "route": res.params["route"], "r_cut": res.params["r_cut"], "far_k": res.params.get("far_k"),
           "far_evaluations": res.params.get("far_evaluations"), "peak_rss_mib": rss,
           "low_power": low_power(res.points, nu_max(n)), "route_digest": route_digest(n),
           "code_digest": code_digest()}
    if n <= quality_up_to:
        nu, P = analysis.radial_spectrum(res.points)
        rec.update(nu_eff=analysis.nu_eff(nu, P, n), omega=analysis.omega(nu, P, n),
                   omega_bands=omega_bands(nu, P, n))
    print(json.dumps(rec))


def read_record(cell: Path) -> dict | None:
    """A finished cell's record, or None where it is missing or half-written (then it is redone)."""
    try:
        return json.loads(cell.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def code_cell(cell: Path, make: Callable[[], dict]) -> dict:
    """The record cached in ``cell`` if the current synthesis code (`code_digest`) made it, else
    ``make()``, stamped with that digest and written to ``cell``."""
    rec = read_record(cell)
    if rec is None or rec.get("code_digest") != code_digest():
        rec = {**make(), "code_digest": code_digest()}
        write_text(cell, json.dumps(rec))
    return rec


def cached_child(cell: Path, n: int, opts: dict, seed: int, quality_up_to: int, label: str, *,
                 run: bool = True) -> dict | None:
    """The record of `child` (n, opts, seed) cached in ``cell``, with ``label`` and the 1-, 5- and
    15-minute load averages before and after; run in a fresh process where the cell is missing or
    was made with another route at ``n`` (`route_digest`) or by other code (`code_digest`). With
    ``run`` False nothing runs: a missing cell or one of another route gives None, one made by
    other code is returned with a warning."""
    rec = read_record(cell)
    if rec is not None and rec.get("route_digest") == route_digest(n):
        if rec.get("code_digest") == code_digest():
            return rec
        if not run:
            print(f"[bench] warning: {cell.name} was made by other synthesis code; kept (--table-only)",
                  file=sys.stderr, flush=True)
            return rec
    if not run:
        return None
    print(f"[bench] n={n} {label} seed {seed} ...", file=sys.stderr, flush=True)
    load0 = os.getloadavg()
    cmd = [sys.executable, "-m", "eval.bench.bench_scaling", str(n), json.dumps(opts), str(seed), str(quality_up_to)]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rec = json.loads(res.strip().splitlines()[-1])
    rec.update(label=label, load_before=list(load0), load_after=list(os.getloadavg()))
    write_text(cell, json.dumps(rec))
    return rec


def _slope(points) -> float:
    """Log-log slope of ``(n, y)`` points (nan for fewer than two)."""
    if len(points) < 2:
        return float("nan")
    x, y = zip(*points)
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def _mean(rows, key):
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def _fmt(x, f):
    return "–" if x is None else format(x, f)


def run(args) -> None:
    """The scaling table, its JSON and its plot under ``args.out``."""
    out = Path(args.out)
    cells = out / "cells"
    configs = [("default", {})] + ([("cells only", BASELINE)] if args.baseline_up_to else [])
    capped = [(f"default, first {args.cap} iterations", {"max_iterations": args.cap})]
    recs = []
    for n in args.sizes:
        # --cap-sizes: the first iterations only (cost per iteration and peak memory, not a full run)
        for label, opts in (capped if n in args.cap_sizes else configs):
            if label == "cells only" and n > args.baseline_up_to:
                continue
            for seed in range(args.seeds):
                key = "-".join(f"{k}{v}" for k, v in sorted(opts.items())) or "default"
                rec = cached_child(cells / f"scaling-n{n}-{key}-s{seed}.json", n, opts, seed, args.quality_up_to,
                                   label, run=not args.table_only)
                if rec is None:
                    continue
                print(f"[bench] {rec}", file=sys.stderr, flush=True)
                recs.append(rec)
    _write(args, out, recs)


def _groups(recs):
    keys = sorted({(r["n"], r["label"]) for r in recs}, key=lambda k: (k[1] == "cells only", k[0]))
    return [(n, lab, [r for r in recs if r["n"] == n and r["label"] == lab]) for n, lab in keys]


def _write(args, out: Path, recs) -> None:
    groups = _groups(recs)
    # one far_k from ALL_PAIRS_UP_TO up (below, "auto" takes more modes): the slopes of that route
    big = [(n, g) for n, lab, g in groups if lab.startswith("default") and n > ALL_PAIRS_UP_TO]
    full = [(n, g) for n, g in big if "max_iterations" not in g[0]["options"]]
    slope = _slope([(n, _mean(g, "cpu")) for n, g in full])
    islope = _slope([(n, _mean(g, "cpu") / _mean(g, "iterations")) for n, g in big])
    cmd = (f"python -m eval bench-synthesis --scaling --sizes {' '.join(map(str, args.sizes))} --seeds {args.seeds} "
           f"--quality-up-to {args.quality_up_to} --baseline-up-to {args.baseline_up_to}"
           + (f" --cap {args.cap} --cap-sizes {' '.join(map(str, args.cap_sizes))}" if args.cap_sizes else ""))
    md = ["# Synthesis scaling: step blue noise, fast profile, the default route against n", "",
          f"Machine: {describe()}; the 1-minute load average before/after each run is in the table (a run's own "
          "threads make about 2 on 2 cores; a load above that means other jobs, which stretch wall seconds, CPU "
          "seconds much less). No GPU was available "
          "for this measurement.", f"Command: `{cmd}`.", "",
          "Each run is a fresh process (seconds: the synthesize call; CPU s: process CPU time, both threads; peak "
          "RSS: the process maximum, Python and the libraries included). Means over the seeds; Omega and nu_eff "
          "are the means of the sets' own values (radial spectrum, Table I's definitions), `low P` the mean "
          "periodogram power over 0 < |k| < nu0/2. `route`: cells+far = cell list at r_cut plus the far field "
          "in frequency space; cells = the cell list alone (the baseline of the same run); far evals = far-field "
          "refreshes per run.", "",
          f"Log-log slope of the default route above {ALL_PAIRS_UP_TO} points (one far_k): CPU seconds per run "
          f"{slope:.2f} (full runs), CPU seconds per iteration {islope:.2f} (capped rows included: their first, hot "
          "iterations refresh the far field every time and carry the set-up, so they overstate it).", "",
          "Capped rows (`first K iterations`) ran only the first K iterations: CPU s per iteration (setup and "
          "the final scoring included) and peak RSS, not a full run.", "",
          "| n | configuration | route | r_cut | far_k | seeds | seconds | CPU s | iterations | CPU ms / iteration | "
          "far evals | peak RSS (MiB) | nu_eff | Omega | low P | load before/after |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, lab, g in groups:
        r0 = g[0]
        md.append(f"| {n} | {lab} | {r0['route']} | {r0['r_cut']} | {_fmt(r0.get('far_k') if r0['route'] == 'cells+far' else None, 'g')} | "
                  f"{len(g)} | {_mean(g, 'seconds'):.1f} | {_mean(g, 'cpu'):.1f} | {_mean(g, 'iterations'):.0f} | "
                  f"{1e3 * _mean(g, 'cpu') / _mean(g, 'iterations'):.0f} | "
                  f"{_fmt(_mean(g, 'far_evaluations'), '.0f')} | {max(r['peak_rss_mib'] for r in g):.0f} | "
                  f"{_fmt(_mean(g, 'nu_eff'), '.3f')} | {_fmt(_mean(g, 'omega'), '.4f')} | {_mean(g, 'low_power'):.2e} | "
                  f"{g[0]['load_before'][0]:.1f} / {g[-1]['load_after'][0]:.1f} |")
    sizes = tuple(sorted({r["n"] for r in recs}))
    md += ["", "![time, Omega, nu_eff and low-frequency power against n](synthesis_scaling.png)", "",
           fp.markdown_line("synthesis", sizes=sizes)]
    write_text(out / "synthesis_scaling.md", "\n".join(md) + "\n")
    write_text(out / "synthesis_scaling.json", json.dumps(fp.stamp_json(
        {"slope_cpu": slope, "slope_cpu_per_iteration": islope, "machine": describe(), "runs": recs},
        "synthesis", sizes=sizes),
        indent=1))
    _plot(groups, out / "synthesis_scaling.png")


def _plot(groups, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..harness.imageio import save_figure
    fig, axes = plt.subplots(1, 4, figsize=(17, 4))
    for lab, mk in (("default", "o-"), ("cells only", "s--")):
        gs = [(n, g) for n, lb, g in groups if lb == lab]
        if not gs:
            continue
        for ax, key in zip(axes, ("cpu", "omega", "nu_eff", "low_power")):
            pts = [(n, _mean(g, key)) for n, g in gs if _mean(g, key) is not None]
            if pts:
                ax.plot(*zip(*pts), mk, label=f"{lab}, CPU s" if key == "cpu" else lab)
        pts = [(n, _mean(g, "seconds")) for n, g in gs]
        axes[0].plot(*zip(*pts), mk, mfc="none", alpha=0.6, label=f"{lab}, wall s")
    axes[1].axhline(0.02, color="gray", lw=0.8, ls=":")
    for ax, lab in zip(axes, ("seconds per set", "Omega", "nu_eff", "mean P below nu0/2")):
        ax.set_xscale("log")
        ax.set_xlabel("n")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axes[0].set_yscale("log")
    axes[3].set_yscale("log")
    fig.suptitle("step blue noise, fast profile: synthesis against n (means over seeds)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    child(int(sys.argv[1]), json.loads(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))
