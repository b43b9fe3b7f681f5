"""The far-field route's knobs at one n: what each costs and what it buys (step, fast profile).

    python -m eval.experiments.farfield_route [--n 16384] [--seed 0] [--spread-seeds 1 2 3] [--out DIR]

One step set per configuration from the same random start (seed): the cell list alone at the
far route's r_cut, the all pairs (no cut-off), the far field at several mode ranges ``far_k`` (units of nu_hex), refresh
thresholds, weights and transform precision (``far_dtype``), and the ring weight exponent of `bnsampler.methods.farfield.FarField`
(``decay``: 0 weighs every mode alike, 2 is the library's). Per row: CPU seconds of the
synthesis, iterations, far-field evaluations, nu_eff and Omega of the set's radial spectrum
(all pairs) and the mean periodogram power below nu0 / 2. Each row is cached under OUT/cells
with the synthesis code's digest (`eval.bench.bench_scaling.code_cell`) and runs again when that
differs. ``--spread-seeds`` adds a table of Omega over more seeds for the `SPREAD` configurations.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from bnsampler import analysis, spectra
from bnsampler.atomic import write_text
from bnsampler.methods import farfield
from bnsampler.methods.common import FAR_R_CUT
from bnsampler.synthesis import synthesize
from bnsampler.units import nu_max

from ..bench.bench_scaling import code_cell, low_power
from ..harness import fingerprint as fp
from ..harness.machine import describe

_FAR = dict(far_field="nufft", r_cut=FAR_R_CUT)  # the far route pinned at any n
CONFIGS = [
    ("all pairs", dict(far_field=None, r_cut=None), 2.0),
    ("cell list alone", dict(far_field=None, r_cut=FAR_R_CUT), 2.0),
    ("far_k 3, decay 0", dict(_FAR, far_k=3.0), 0.0),
    ("far_k 3", dict(_FAR, far_k=3.0), 2.0),
    ("far_k 3, far_dtype float64", dict(_FAR, far_k=3.0, far_dtype="float64"), 2.0),
    ("far_k 3, far_weight 3", dict(_FAR, far_k=3.0, far_weight=3.0), 2.0),
    ("far_k 3, far_refresh 0 (every iteration)", dict(_FAR, far_k=3.0, far_refresh=0.0), 2.0),
    ("far_k 3, far_refresh 0.3", dict(_FAR, far_k=3.0, far_refresh=0.3), 2.0),
    ("far_k 6", dict(_FAR, far_k=6.0), 2.0),
    ("far_k 12", dict(_FAR, far_k=12.0), 2.0),
    ("far_k 12, far_dtype float64", dict(_FAR, far_k=12.0, far_dtype="float64"), 2.0),
    ("far_k 12, far_refresh 0.3", dict(_FAR, far_k=12.0, far_refresh=0.3), 2.0),
]


def _run(n: int, seed: int, opts: dict, decay: float) -> dict:
    init = farfield.FarField.__init__
    defaults = list(init.__defaults__)
    names = init.__code__.co_varnames[:init.__code__.co_argcount]
    at = names.index("decay") - (len(names) - len(defaults))  # the ring weight exponent's default
    defaults[at] = decay
    init.__defaults__ = tuple(defaults)
    try:
        c0, load0 = time.process_time(), os.getloadavg()[0]
        res = synthesize(spectra.StepSpectrum(1.0), n, seed=seed, profile="fast", **opts)
        cpu = time.process_time() - c0
    finally:
        defaults[at] = 2.0
        init.__defaults__ = tuple(defaults)
    nu, P = analysis.radial_spectrum(res.points)
    return {"cpu": cpu, "wall": res.seconds, "iterations": res.iterations, "route": res.params["route"],
            "far_evaluations": res.params.get("far_evaluations"), "nu_eff": analysis.nu_eff(nu, P, n),
            "omega": analysis.omega(nu, P, n), "low_power": low_power(res.points, nu_max(n)),
            "load": [load0, os.getloadavg()[0]]}


#: the configurations whose Omega the second table gives over more seeds (``--spread-seeds``)
SPREAD = ("far_k 3", "far_k 3, far_dtype float64", "far_k 12", "far_k 12, far_dtype float64")


def _spread_md(a, configs: dict, rows, cell_of) -> list[str]:
    """The second table: Omega of each `SPREAD` configuration over the seed and ``--spread-seeds``."""
    first = dict(rows)
    md = ["", f"## Omega over seeds ({', '.join(map(str, [a.seed, *a.spread_seeds]))})", "",
          "The same configurations from more random starts (one set per seed); wall s = mean over the seeds.", "",
          "| configuration | Omega per seed | Omega mean ± sd | wall s |", "|---|---|---|---|"]
    for label in SPREAD:
        opts, decay = configs[label]
        recs = [first[label]] + [code_cell(cell_of(label, s), lambda s=s: _run(a.n, s, opts, decay))
                                 for s in a.spread_seeds]
        om = np.array([r["omega"] for r in recs])
        md.append(f"| {label} | {' / '.join(f'{x:.4f}' for x in om)} | {om.mean():.4f} ± {om.std(ddof=1):.4f} | "
                  f"{np.mean([r['wall'] for r in recs]):.1f} |")
        print(md[-1], flush=True)
    return md


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", help="run only these configuration labels")
    ap.add_argument("--spread-seeds", type=int, nargs="*", default=[], dest="spread_seeds",
                    help="more seeds for the configurations of SPREAD (their Omega over seeds, a second table)")
    ap.add_argument("--out", default="eval/results/synthesis")
    a = ap.parse_args(argv)
    cells = Path(a.out) / "cells"

    def cell_of(label: str, seed: int) -> Path:
        return cells / f"farfield_route-n{a.n}-s{seed}-{label.replace(' ', '_').replace(',', '')}.json"

    rows = []
    for label, opts, decay in CONFIGS:
        cell = cell_of(label, a.seed)
        if a.only and label not in a.only and not cell.exists():
            continue
        rec = code_cell(cell, lambda: _run(a.n, a.seed, opts, decay))
        print(label, rec, flush=True)
        rows.append((label, rec))
    md = [f"# The far-field route's knobs (step, fast profile, n = {a.n}, seed {a.seed})", "",
          f"Machine: {describe()}; the 1-minute load average before/after each row is in the table (a run's own "
          "threads make about 2 on 2 cores; more means other jobs, which stretch wall seconds, CPU seconds much less). Command: "
          f"`python -m eval.experiments.farfield_route --n {a.n} --seed {a.seed}"
          + (" --spread-seeds " + " ".join(map(str, a.spread_seeds)) if a.spread_seeds else "") + "`. One set per row from the same "
          "random start; Omega's seed spread at this n is in synthesis_scaling.md. decay = the ring weight "
          "exponent (weights m_rho (nu_hex / rho)^decay); `low P` = mean periodogram power over 0 < |k| < nu0/2.", "",
          "| configuration | route | CPU s | wall s | iterations | far evals | nu_eff | Omega | low P | load |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in rows:
        fe = "–" if r["far_evaluations"] is None else r["far_evaluations"]
        md.append(f"| {label} | {r['route']} | {r['cpu']:.1f} | {r['wall']:.1f} | {r['iterations']} | {fe} | {r['nu_eff']:.3f} | "
                  f"{r['omega']:.4f} | {r['low_power']:.2e} | {r['load'][0]:.1f} / {r['load'][1]:.1f} |")
    if a.spread_seeds:
        md += _spread_md(a, {label: (opts, decay) for label, opts, decay in CONFIGS}, rows, cell_of)
    md += ["", fp.markdown_line("synthesis", sizes=(a.n,))]
    write_text(Path(a.out) / f"farfield_route{'' if a.n == 16384 else f'_{a.n}'}.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
