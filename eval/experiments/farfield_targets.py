"""The far-field route on the other targets: single-peak (Fig. 5e-paper) at 4096 and beyond.

    python -m eval.experiments.farfield_targets [--sizes 4096 65536] [--seed 0] [--out DIR]

One set per (target, n, route) from the same seed, fast profile: the default route and, above
4096 points, the cell list alone (``far_field=None``). Per row: CPU seconds, the route, nu_eff and
Omega of the radial spectrum (all pairs), and where its peak sits and how high it is against the
target's own peak (units of nu_max): the preset's parameters are the same at every n, so the
peak should be too. Each row is cached under OUT/cells with the synthesis code's digest
(`eval.bench.bench_scaling.code_cell`) and runs again when that differs.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from bnsampler import analysis, spectra
from bnsampler.atomic import write_text
from bnsampler.methods.common import FAR_R_CUT
from bnsampler.synthesis import synthesize
from bnsampler.units import nu_max

from ..bench.bench_scaling import code_cell
from ..harness import fingerprint as fp
from ..harness.machine import describe


def _target():
    from bnsampler.spectra.presets import get_spectrum
    return get_spectrum("e-paper")  # the single-peak pattern's default (Fig. 5e as the paper prints it)


def _peak(nu, P, n):
    sel = (nu > 0.5 * nu_max(n)) & (nu < 3.0 * nu_max(n))
    i = int(np.argmax(np.where(sel, P, -np.inf)))
    return float(nu[i] / nu_max(n)), float(P[i])


def _run(n: int, seed: int, opts: dict) -> dict:
    target = _target()
    c0, load0 = time.process_time(), os.getloadavg()[0]
    res = synthesize(target, n, seed=seed, profile="fast", allow_unrealizable=True, **opts)
    cpu = time.process_time() - c0
    nu, P = analysis.radial_spectrum(res.points)
    tnu = np.linspace(0.5, 3.0, 2001) * nu_max(n)
    tP = target.power(tnu, n)
    k = int(np.argmax(tP))
    pk, ph = _peak(nu, P, n)
    return {"cpu": cpu, "route": res.params["route"], "far_k": res.params.get("far_k"),
            "nu_eff": analysis.nu_eff(nu, P, n), "omega": analysis.omega(nu, P, n), "peak_nu": pk, "peak_P": ph,
            "target_peak_nu": float(tnu[k] / nu_max(n)), "target_peak_P": float(tP[k]),
            "load": [load0, os.getloadavg()[0]]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4096, 65536])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="eval/results/synthesis")
    a = ap.parse_args(argv)
    cells = Path(a.out) / "cells"
    rows = []
    for n in a.sizes:
        for label, opts in [("default", {})] + ([("cell list alone", {"far_field": None, "r_cut": FAR_R_CUT})]
                                                if n > 4096 else []):
            cell = cells / f"farfield_targets-single-peak-n{n}-s{a.seed}-{label.replace(' ', '_')}.json"
            rec = code_cell(cell, lambda: _run(n, a.seed, opts))
            print(n, label, rec, flush=True)
            rows.append((n, label, rec))
    md = ["# The far-field route on single-peak blue noise (Fig. 5e-paper)", "",
          f"Machine: {describe()} (1-minute load before/after each row). Command: "
          f"`python -m eval.experiments.farfield_targets --sizes {' '.join(map(str, a.sizes))} --seed {a.seed}`. "
          "One set per row, fast profile; the preset's parameters (nu0, p0, sigma at 4096 points) at every n. "
          "Peak: the largest value of the set's radial spectrum on 0.5-3 nu_max, against the target's.", "",
          "| n | configuration | route | CPU s | nu_eff | Omega | peak at (nu_max) | peak P | target peak at | target peak P | load |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, label, r in rows:
        md.append(f"| {n} | {label} | {r['route']} | {r['cpu']:.1f} | {r['nu_eff']:.3f} | {r['omega']:.4f} | "
                  f"{r['peak_nu']:.3f} | {r['peak_P']:.2f} | {r['target_peak_nu']:.3f} | {r['target_peak_P']:.2f} | "
                  f"{r['load'][0]:.1f} / {r['load'][1]:.1f} |")
    md += ["", fp.markdown_line("synthesis", sizes=tuple(a.sizes))]
    write_text(Path(a.out) / "farfield_targets.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
