"""The transforms of the synthesis far field: finufft against the direct sums, precision and settings.

    python -m eval.experiments.farfield_nufft [--sizes 4096 16384 65536] [--far-k 3 12] [--out DIR]

For each n and far_k (modes 0 < |k| <= far_k nu_hex): the structure factor S(k) of n uniform
points by finufft's full-plane type-1 transform (tolerance 1e-6, upsampling 2 and 1.25) and by
the direct sums (`bnsampler.analysis.periodogram`'s factorised matrix product, BLAS), with their
largest relative difference; one far-field evaluation (`FarField.energy_and_gradient`: type 1 on
the half plane k_y >= 0, the ring and coefficient passes, one type 2) in float64 and in float32,
against the full-plane evaluation with the passes in numpy (`FullPlane.energy_and_gradient`, the
reference for what the half plane and the numba passes save) and against a two-column type 2
(one column per gradient component, `FullPlane.two_column_gradient`), each with the largest
relative difference of E and of the gradient. Best of ``--repeats`` wall seconds; the machine
line records the load.

The second table measures finufft's threads, tolerance and precision (`farfield.THREADS`,
`farfield.TYPE1_THREADS`, `farfield.EPS`, the synthesis option ``far_dtype``): one evaluation's wall and CPU seconds on a
finished step set (the default synthesis, so the low frequencies carry the small power they end
with), and its error against a float64 evaluation at tolerance 1e-12: the gradient's (max abs
difference over max abs) and the ring means' (the largest relative difference of a ring mean).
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
from bnsampler.methods import farfield
from bnsampler.methods.farfield import UPSAMPLING, FarField
from bnsampler.units import nu_hex

from ..harness import fingerprint as fp
from ..harness.machine import describe


class FullPlane:
    """The far-field evaluation on the full mode plane with the passes over the modes in numpy
    (its own finufft plans, float64, at ``ff``'s tolerance): the reference of the first table."""

    def __init__(self, ff: FarField):
        import finufft
        K = ff.K
        self.ff, shape = ff, (2 * K + 1, 2 * K + 1)
        self.idx = np.flatnonzero(ff.keep)
        self.ring = ff.ring.ravel()[self.idx]
        k = np.arange(-K, K + 1, dtype=np.float64)
        self.kx = np.broadcast_to(k[:, None], shape).ravel()[self.idx]
        self.ky = np.broadcast_to(k[None, :], shape).ravel()[self.idx]
        kw = dict(eps=ff.eps, upsampfac=UPSAMPLING if ff.eps >= 1e-8 else 2.0)
        self.p1 = finufft.Plan(1, shape, 1, isign=-1, **kw, nthreads=farfield.TYPE1_THREADS)
        self.p2 = finufft.Plan(2, shape, 1, isign=1, **kw)
        self.p22 = finufft.Plan(2, shape, 2, isign=1, **kw)

    def _aS(self, points: np.ndarray):
        ff = self.ff
        x, y = 2 * np.pi * points[:, 0], 2 * np.pi * points[:, 1]
        self.p1.setpts(x, y)
        S = self.p1.execute(np.ones(len(points), dtype=np.complex128))
        s = S.ravel()[self.idx]
        Pbar = np.bincount(self.ring, weights=(s.real ** 2 + s.imag ** 2) / ff.n, minlength=len(ff.m)) / np.maximum(ff.m, 1)
        E, a = ff.ring_energy(Pbar)
        return E, a[self.ring] * s, (x, y)

    def energy_and_gradient(self, points: np.ndarray) -> tuple[float, np.ndarray]:
        """``(E_far, dE_far/dx)``: full type 1, numpy passes, one type 2 of ``a S (k_x + i k_y)``."""
        E, aS, xy = self._aS(points)
        coef = np.zeros((2 * self.ff.K + 1) ** 2, dtype=np.complex128)
        coef[self.idx] = aS * (self.kx + 1j * self.ky)
        self.p2.setpts(*xy)
        c = self.p2.execute(coef.reshape(2 * self.ff.K + 1, -1))
        return E, (-4.0 * np.pi / self.ff.n) * np.stack([c.imag, -c.real], axis=1)

    def two_column_gradient(self, points: np.ndarray) -> np.ndarray:
        """``dE_far/dx`` by a two-column type 2 (one column per component)."""
        _, aS, xy = self._aS(points)
        n2 = (2 * self.ff.K + 1) ** 2
        coef = np.zeros((2, n2), dtype=np.complex128)
        coef[0, self.idx] = aS * self.kx
        coef[1, self.idx] = aS * self.ky
        self.p22.setpts(*xy)
        c = self.p22.execute(coef.reshape(2, 2 * self.ff.K + 1, -1))
        return (-4.0 * np.pi / self.ff.n) * c.imag.T


def _best(fn, repeats: int) -> float:
    return _best_wall_cpu(fn, repeats)[0]


def _best_wall_cpu(fn, repeats: int) -> tuple[float, float]:
    """The best wall seconds of ``repeats`` calls, and that call's CPU seconds (process, all threads)."""
    best = (math.inf, math.inf)
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - t, time.process_time() - c))
    return best


#: the settings the second table compares: (finufft threads of the type 2, of the type 1, precision,
#: tolerance; None: `farfield.EPS`); the library's are (2, 1, ..., None)
SETTINGS = ((2, 1, "float64", None), (1, 1, "float64", None), (2, 2, "float64", None), (2, 1, "float64", 1e-4),
            (2, 1, "float64", 1e-3), (2, 1, "float32", None), (1, 1, "float32", None), (2, 2, "float32", None),
            (2, 1, "float32", 1e-3))


def settings_rows(n: int, far_k: float, repeats: int) -> list[tuple]:
    """``(n, far_k, threads, type-1 threads, dtype, eps, wall s, CPU s, gradient err, ring-mean err)``
    per `SETTINGS`."""
    from bnsampler.synthesis import synthesize
    p = synthesize(spectra.StepSpectrum(1.0), n, seed=0, profile="fast").points
    power = spectra.StepSpectrum(1.0).power
    ref = FarField(n, power, far_k, eps=1e-12)
    S0 = ref.structure_factor(p)
    P0, g0 = ref.ring_power(S0), ref.energy_and_gradient(p)[1]
    rings = ref.m > 0
    rows = []
    for threads, threads1, dtype, eps in SETTINGS:
        saved, farfield.TYPE1_THREADS = farfield.TYPE1_THREADS, threads1
        try:
            ff = FarField(n, power, far_k, eps=eps, threads=threads, dtype=dtype)
        finally:
            farfield.TYPE1_THREADS = saved
        ff.energy_and_gradient(p)
        wall, cpu = _best_wall_cpu(lambda: ff.energy_and_gradient(p), repeats)
        g = ff.energy_and_gradient(p)[1]
        P = ff.ring_power(ff.structure_factor(p))
        rows.append((n, far_k, threads, threads1, dtype, ff.eps, wall, cpu, float(np.abs(g - g0).max() / np.abs(g0).max()),
                     float((np.abs(P - P0)[rings] / P0[rings]).max())))
        print(rows[-1], flush=True)
    return rows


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
    ap.add_argument("--settings-sizes", type=int, nargs="+", default=[65536, 262144], dest="settings_sizes",
                    help="sizes of the threads/tolerance table (at far_k 3 and 12 up to 65536 points, 3 beyond)")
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
            f32 = FarField(n, spectra.StepSpectrum(1.0).power, fk, dtype="float32")
            full = FullPlane(ff)
            ff.energy_and_gradient(p), f32.energy_and_gradient(p)  # the passes' kernels: compiled or loaded from numba's cache
            t_eval = _best(lambda: ff.energy_and_gradient(p), a.repeats)
            t_32 = _best(lambda: f32.energy_and_gradient(p), a.repeats)
            t_full = _best(lambda: full.energy_and_gradient(p), a.repeats)
            t_two = _best(lambda: full.two_column_gradient(p), a.repeats)
            (E1, g1), (E2, g2), (E3, g3) = ff.energy_and_gradient(p), f32.energy_and_gradient(p), full.energy_and_gradient(p)
            g4 = full.two_column_gradient(p)
            def rel(Ea, ga, Eb, gb):
                return abs(Ea - Eb) / abs(Eb), float(np.abs(ga - gb).max() / np.abs(gb).max())
            rows.append((n, fk, shape[0] ** 2, res[2.0], res[1.25], t_dir, err, t_eval, t_full, *rel(E1, g1, E3, g3),
                         t_two, rel(E1, g1, E3, g4)[1], t_32, *rel(E2, g2, E1, g1)))
            print(rows[-1], flush=True)
    srows = [r for n in a.settings_sizes for fk in a.far_k if fk <= 3.0 or n <= 65536
             for r in settings_rows(n, fk, a.repeats)]
    md = ["# The far field's transforms: finufft against the direct sums", "",
          f"Machine: {describe()}: load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
          f"finufft {finufft.__version__}. Command: `python -m eval.experiments.farfield_nufft --sizes "
          f"{' '.join(map(str, a.sizes))} --far-k {' '.join(f'{k:g}' for k in a.far_k)} --repeats {a.repeats} --settings-sizes "
          f"{' '.join(map(str, a.settings_sizes))}`. "
          f"Best of {a.repeats} wall "
          "seconds (the direct sums: one run). `direct` = the factorised sums of `analysis.periodogram` "
          "(numpy/BLAS matrix products, O(n K)); `rel. diff.` = max |S_nufft - S_direct| / max |S_direct|.", "",
          "| n | far_k (nu_hex) | modes | type 1, upsampling 2 (s) | type 1, upsampling 1.25 (s) | direct (s) | rel. diff. "
          "| evaluation, float64 (s) | full plane, numpy passes (s; evaluation / this) | E, gradient rel. diff. "
          "| two-column type 2 (s) | gradient rel. diff. | evaluation, float32 (s; / float64) | E, gradient rel. diff. to float64 |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, fk, m, t2, t125, td, err, te, tf, ed, gd, tt, gtd, t32, e32, g32 in rows:
        md.append(f"| {n} | {fk:g} | {m} | {t2:.3f} | {t125:.3f} | {td:.3f} | {err:.1e} | {te:.3f} | {tf:.3f} ({te / tf:.2f}x) "
                  f"| {ed:.0e}, {gd:.0e} | {tt:.3f} | {gtd:.1e} | {t32:.3f} ({t32 / te:.2f}x) | {e32:.0e}, {g32:.0e} |")
    md += ["", "## finufft's threads, tolerance and precision in the synthesis", "",
           "One far-field evaluation (type 1, the ring passes, type 2) on a finished step set (the default "
           "synthesis, seed 0); best of the repeats (wall) and that run's CPU seconds; errors against float64 at "
           "tolerance 1e-12 (`tolerance`: the one finufft ran at; float32 raises it to at least its rounding "
           "limit, `farfield.single_floor`): "
           "`gradient err.` = max |g - g_ref| / max |g_ref|, `ring-mean err.` = max over rings of "
           "|Pbar - Pbar_ref| / Pbar_ref.", "",
           "| n | far_k (nu_hex) | type-2 threads | type-1 threads | precision | tolerance | wall s | CPU s | gradient err. "
           "| ring-mean err. |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for n, fk, th, th1, dt, eps, w, c, ge, pe in srows:
        md.append(f"| {n} | {fk:g} | {th} | {th1} | {dt} | {eps:.1e} | {w:.3f} | {c:.3f} | {ge:.1e} | {pe:.1e} |")
    md += ["", fp.markdown_line("none")]
    write_text(Path(a.out) / "farfield_nufft.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
