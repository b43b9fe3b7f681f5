"""The transforms of the synthesis far field: finufft against the direct sums, and its upsampling.

    python -m eval.experiments.farfield_nufft [--sizes 4096 16384 65536] [--far-k 3 12] [--out DIR]

For each n and far_k (modes 0 < |k| <= far_k nu_hex): the structure factor S(k) of n uniform
points by finufft's type-1 transform (tolerance 1e-6, upsampling 2 and 1.25) and by the direct
sums (`bnsampler.analysis.periodogram`'s factorised matrix product, BLAS), with their largest
relative difference; and one far-field evaluation (`FarField.energy_and_gradient`: type 1 plus
one type 2) against the same evaluation with a two-column type 2 (one column per gradient
component, `two_column_gradient`), with the largest relative difference of the two gradients.
Best of ``--repeats`` wall seconds; the machine line records the load.
"""
from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

from bnsampler import spectra
from bnsampler.atomic import write_text
from bnsampler.methods.farfield import UPSAMPLING, FarField
from bnsampler.units import nu_hex

from ..harness import fingerprint as fp
from ..harness.machine import describe


def two_column_gradient(ff: FarField, points: np.ndarray) -> np.ndarray:
    """``dE_far/dx`` of ``points`` by a two-column type-2 transform (one column per component)."""
    import finufft
    K = ff.K
    plan = finufft.Plan(2, (2 * K + 1, 2 * K + 1), 2, eps=1e-6, isign=1, upsampfac=UPSAMPLING)
    _, aS = ff.mode_coefficients(ff.structure_factor(points))
    coef = np.zeros((2, (2 * K + 1) ** 2), dtype=np.complex128)
    coef[0, ff._idx] = aS * ff._kx
    coef[1, ff._idx] = aS * ff._ky
    plan.setpts(*ff._xy)
    c = plan.execute(coef.reshape(2, 2 * K + 1, 2 * K + 1))
    return (-4.0 * np.pi / ff.n) * c.imag.T


def _best(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def _direct(p: np.ndarray, K: int) -> np.ndarray:
    k = np.arange(-K, K + 1, dtype=np.float64)
    S = np.zeros((2 * K + 1, 2 * K + 1), dtype=np.complex128)
    for s in range(0, len(p), 2048):
        q = p[s:s + 2048]
        S += np.exp(-2j * np.pi * np.outer(q[:, 0], k)).T @ np.exp(-2j * np.pi * np.outer(q[:, 1], k))
    return S


def main(argv=None) -> None:
    import finufft
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[4096, 16384, 65536])
    ap.add_argument("--far-k", type=float, nargs="+", default=[3.0, 12.0], dest="far_k")
    ap.add_argument("--direct-up-to", type=int, default=16384, dest="direct_up_to")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="eval/results/synthesis")
    a = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    rows = []
    for n in a.sizes:
        p = np.random.default_rng(0).random((n, 2))
        x, y = 2 * np.pi * p[:, 0], 2 * np.pi * p[:, 1]
        for fk in a.far_k:
            K = int(math.floor(fk * nu_hex(n)))
            shape = (2 * K + 1, 2 * K + 1)
            one = np.ones(n, dtype=np.complex128)
            res = {}
            for up in (2.0, 1.25):
                plan = finufft.Plan(1, shape, 1, eps=1e-6, isign=-1, upsampfac=up)
                res[up] = _best(lambda: (plan.setpts(x, y), plan.execute(one)), a.repeats)
                S = plan.execute(one)
            t_dir, err = float("nan"), float("nan")
            if n <= a.direct_up_to and fk <= 3.0:
                t_dir = _best(lambda: _direct(p, K), 1)
                Sd = _direct(p, K)
                err = float(np.abs(S - Sd).max() / np.abs(Sd).max())
            ff = FarField(n, spectra.StepSpectrum(1.0).power, fk)
            t_eval = _best(lambda: ff.energy_and_gradient(p), a.repeats)
            t_two = _best(lambda: two_column_gradient(ff, p), a.repeats)
            g1, g2 = ff.energy_and_gradient(p)[1], two_column_gradient(ff, p)
            gdiff = float(np.abs(g1 - g2).max() / np.abs(g2).max())
            rows.append((n, fk, shape[0] ** 2, res[2.0], res[1.25], t_dir, err, t_eval, t_two, gdiff))
            print(rows[-1], flush=True)
    md = ["# The far field's transforms: finufft against the direct sums", "",
          f"Machine: {describe()}, shared: load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
          f"finufft {finufft.__version__}. Command: `python -m eval.experiments.farfield_nufft --sizes "
          f"{' '.join(map(str, a.sizes))} --far-k {' '.join(f'{k:g}' for k in a.far_k)} --repeats {a.repeats}`. "
          f"Best of {a.repeats} wall "
          "seconds (the direct sums: one run). `direct` = the factorised sums of `analysis.periodogram` "
          "(numpy/BLAS matrix products, O(n K)); `rel. diff.` = max |S_nufft - S_direct| / max |S_direct|.", "",
          "| n | far_k (nu_hex) | modes | type 1, upsampling 2 (s) | type 1, upsampling 1.25 (s) | direct (s) | rel. diff. "
          "| far-field evaluation (s) | with a two-column type 2 (s) | gradient rel. diff. |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for n, fk, m, t2, t125, td, err, te, tt, gd in rows:
        md.append(f"| {n} | {fk:g} | {m} | {t2:.3f} | {t125:.3f} | {td:.3f} | {err:.1e} | {te:.3f} | {tt:.3f} | {gd:.1e} |")
    md += ["", fp.markdown_line("none")]
    write_text(Path(a.out) / "farfield_nufft.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
