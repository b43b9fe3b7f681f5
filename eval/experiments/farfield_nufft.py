"""The transforms of the synthesis far field: finufft against the direct sums, and its upsampling.

    python -m eval.experiments.farfield_nufft [--sizes 4096 16384 65536] [--far-k 3 12] [--out DIR]

For each n and far_k (modes 0 < |k| <= far_k nu_hex): the structure factor S(k) of n uniform
points by finufft's type-1 transform (tolerance 1e-6, upsampling 2 and 1.25) and by the direct
sums (`bnsampler.analysis.periodogram`'s factorised matrix product, BLAS), with their largest
relative difference; and one far-field evaluation (`FarField.energy_and_gradient`: type 1 plus
one type 2) against the same evaluation with a two-column type 2 (one column per gradient
component, `two_column_gradient`), with the largest relative difference of the two gradients,
and against the same evaluation with the passes over the modes in numpy (`numpy_passes_gradient`);
and the type-1 transform on the half plane k_y >= 0 only (`half_plane_structure_factor`: the
other half is the conjugate), against the full one.
Best of ``--repeats`` wall seconds; the machine line records the load.

The second table measures finufft's threads and tolerance (`farfield.THREADS`, `heck2013.FAR_EPS`): one evaluation's wall and CPU seconds on a partly converged step set (a
short synthesis, so that the low frequencies carry the small power they have in a run), and its
error against an evaluation at tolerance 1e-12: the gradient's (max abs difference over max abs)
and the ring means' (the largest relative difference of a ring mean ``Pbar_rho``).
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


def half_plane_plan(K: int, eps: float = 1e-6, **opts):
    """The type-1 plan of `half_plane_structure_factor`: shape ``(2K+1, 2s+1)``, ``s = ceil(K/2)``."""
    import finufft
    return finufft.Plan(1, (2 * K + 1, 2 * (-(-K // 2)) + 1), 1, eps=eps, isign=-1, **opts)


def half_plane_structure_factor(plan, x: np.ndarray, y: np.ndarray, K: int) -> np.ndarray:
    """``S(k)`` for ``0 <= k_y <= K`` only (the rest is ``S(-k) = conj S(k)``), by `half_plane_plan`:
    strengths ``exp(-i s y)`` shift ``k_y' in [-s, s]`` to ``k_y = k_y' + s``. Returns the
    ``(2K+1, K+1)`` columns ``k_y = 0..K``."""
    s = -(-K // 2)
    plan.setpts(x, y)
    return plan.execute(np.exp(-1j * s * y))[:, :K + 1]


def numpy_passes_gradient(ff: FarField, points: np.ndarray) -> tuple[float, np.ndarray]:
    """`FarField.energy_and_gradient` with the passes over the modes in numpy (fancy indexing and
    ``bincount``) instead of its numba kernels: the reference for what those kernels save."""
    S = ff.structure_factor(points)
    s = S.ravel()[ff._idx]
    Pbar = np.bincount(ff._ring, weights=(s.real ** 2 + s.imag ** 2) / ff.n, minlength=len(ff.m)) / np.maximum(ff.m, 1)
    E, a = ff.ring_energy(Pbar)
    aS = a[ff._ring] * s
    coef = np.zeros(S.size, dtype=np.complex128)
    coef[ff._idx] = aS * (ff._kx + 1j * ff._ky)
    ff._p2.setpts(*ff._xy)
    c = ff._p2.execute(coef.reshape(S.shape))
    return E, (-4.0 * np.pi / ff.n) * np.stack([c.imag, -c.real], axis=1)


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


#: the settings the second table compares: (finufft threads, tolerance)
SETTINGS = ((2, 1e-6), (1, 1e-6), (2, 1e-5), (2, 1e-4), (2, 1e-3))


def settings_rows(n: int, far_k: float, repeats: int) -> list[tuple]:
    """``(n, far_k, threads, eps, wall s, CPU s, gradient err, ring-mean err)`` per `SETTINGS`."""
    from bnsampler.patterns.synthesized import run_step
    p = run_step(n, seed=0, max_iterations=30).points
    power = spectra.StepSpectrum(1.0).power
    ref = FarField(n, power, far_k, eps=1e-12)
    S0 = ref.structure_factor(p)
    P0, g0 = ref.ring_power(S0), ref.energy_and_gradient(p)[1]
    rings = ref.m > 0
    rows = []
    for threads, eps in SETTINGS:
        ff = FarField(n, power, far_k, eps=eps, threads=threads)
        wall, cpu = _best_wall_cpu(lambda: ff.energy_and_gradient(p), repeats)
        g = ff.energy_and_gradient(p)[1]
        P = ff.ring_power(ff.structure_factor(p))
        rows.append((n, far_k, threads, eps, wall, cpu, float(np.abs(g - g0).max() / np.abs(g0).max()),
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
            half = half_plane_plan(K, upsampfac=UPSAMPLING)
            t_half = _best(lambda: half_plane_structure_factor(half, x, y, K), a.repeats)
            half_diff = float(np.abs(half_plane_structure_factor(half, x, y, K) - S[:, K:]).max() / np.abs(S).max())
            t_dir, err = float("nan"), float("nan")
            if n <= a.direct_up_to and fk <= 3.0:
                t_dir = _best(lambda: _direct(p, K), 1)
                Sd = _direct(p, K)
                err = float(np.abs(S - Sd).max() / np.abs(Sd).max())
            ff = FarField(n, spectra.StepSpectrum(1.0).power, fk)
            ff.energy_and_gradient(p)  # the mode passes' kernels: compiled or loaded from numba's cache
            t_eval = _best(lambda: ff.energy_and_gradient(p), a.repeats)
            t_two = _best(lambda: two_column_gradient(ff, p), a.repeats)
            t_np = _best(lambda: numpy_passes_gradient(ff, p), a.repeats)
            (E1, g1), g2, (E3, g3) = ff.energy_and_gradient(p), two_column_gradient(ff, p), numpy_passes_gradient(ff, p)
            gdiff = float(np.abs(g1 - g2).max() / np.abs(g2).max())
            npdiff = (abs(E1 - E3) / E3, float(np.abs(g1 - g3).max() / np.abs(g3).max()))
            rows.append((n, fk, shape[0] ** 2, res[2.0], res[1.25], t_dir, err, t_eval, t_two, gdiff, t_np, *npdiff,
                         t_half, half_diff))
            print(rows[-1], flush=True)
    srows = [r for n in a.settings_sizes for fk in a.far_k if fk <= 3.0 or n <= 65536
             for r in settings_rows(n, fk, a.repeats)]
    md = ["# The far field's transforms: finufft against the direct sums", "",
          f"Machine: {describe()}, shared: load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
          f"finufft {finufft.__version__}. Command: `python -m eval.experiments.farfield_nufft --sizes "
          f"{' '.join(map(str, a.sizes))} --far-k {' '.join(f'{k:g}' for k in a.far_k)} --repeats {a.repeats} --settings-sizes "
          f"{' '.join(map(str, a.settings_sizes))}`. "
          f"Best of {a.repeats} wall "
          "seconds (the direct sums: one run). `direct` = the factorised sums of `analysis.periodogram` "
          "(numpy/BLAS matrix products, O(n K)); `rel. diff.` = max |S_nufft - S_direct| / max |S_direct|.", "",
          "| n | far_k (nu_hex) | modes | type 1, upsampling 2 (s) | type 1, upsampling 1.25 (s) | direct (s) | rel. diff. "
          "| far-field evaluation (s) | with a two-column type 2 (s) | gradient rel. diff. "
          "| with the mode passes in numpy (s; evaluation / this) | E, gradient rel. diff. "
          "| type 1 on the half plane k_y >= 0 (s; / upsampling 1.25) | its rel. diff. |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, fk, m, t2, t125, td, err, te, tt, gd, tn, ed, gnd, th, hd in rows:
        md.append(f"| {n} | {fk:g} | {m} | {t2:.3f} | {t125:.3f} | {td:.3f} | {err:.1e} | {te:.3f} | {tt:.3f} | {gd:.1e} "
                  f"| {tn:.3f} ({te / tn:.2f}x) | {ed:.0e}, {gnd:.0e} | {th:.3f} ({th / t125:.2f}x) | {hd:.0e} |")
    md += ["", "## finufft's threads and tolerance in the synthesis", "",
           "One far-field evaluation (type 1, the ring passes, type 2) on a step set after 30 iterations of "
           "its synthesis; best of the repeats (wall) and that run's CPU seconds; errors against tolerance 1e-12: "
           "`gradient err.` = max |g - g_ref| / max |g_ref|, `ring-mean err.` = max over rings of "
           "|Pbar - Pbar_ref| / Pbar_ref.", "",
           "| n | far_k (nu_hex) | threads | tolerance | wall s | CPU s | gradient err. | ring-mean err. |",
           "|---|---|---|---|---|---|---|---|"]
    for n, fk, th, eps, w, c, ge, pe in srows:
        md.append(f"| {n} | {fk:g} | {th} | {eps:.0e} | {w:.3f} | {c:.3f} | {ge:.1e} | {pe:.1e} |")
    md += ["", fp.markdown_line("none")]
    write_text(Path(a.out) / "farfield_nufft.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
