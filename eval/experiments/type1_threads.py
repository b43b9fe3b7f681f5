"""The far field's type-1 transform on one thread and on two: time, its parts, and reproducibility.

    python -m eval.experiments.type1_threads [--sizes 65536 262144 1048576] [--far-k 3] [--repeats 10]

The synthesis runs the type-1 transform (the structure factor on the half plane k_y >= 0) on one
thread (`farfield.TYPE1_THREADS`), because finufft's spreading threads add their subgrids to the
fine grid in the order they finish. This measures what that costs and where the time goes, with
the plan `FarField` makes (its modes, precision, tolerance and upsampling) on ``n`` uniform
points:

- the best wall seconds of ``--repeats`` executions with one thread, with two, and with two
  threads and two subproblems only (finufft's ``spread_max_sp_size`` = n);
- how many of those executions gave a structure factor that differs in any bit from the first;
- the transform's parts: the same plan executed on 16 points, whose spreading is negligible, is the
  FFT and the deconvolution; the one-thread time less that is the spreading.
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
from bnsampler.methods.farfield import FarField

from ..harness import fingerprint as fp
from ..harness.machine import describe

#: (label, finufft threads, extra options given n): the configurations of the first table
CONFIGS = (("1 thread", 1, lambda n: {}), ("2 threads", 2, lambda n: {}),
           ("2 threads, 2 subproblems", 2, lambda n: {"spread_max_sp_size": int(n)}))
FEW = 16  # points of the plan whose execution is the FFT and the deconvolution alone


def _plan(ff: FarField, threads: int, **opts):
    import finufft
    return finufft.Plan(1, (2 * ff.K + 1, ff.K + 1), 1, isign=-1, eps=ff.eps, dtype=farfield.DTYPES[ff.dtype.name],
                        upsampfac=farfield.UPSAMPLING, nthreads=threads, **opts)


def _executions(plan, x, y, c, repeats: int) -> tuple[float, int]:
    """(best wall seconds of ``repeats`` executions, how many differ in any bit from the first)."""
    plan.setpts(x, y)
    first = plan.execute(c).copy()
    best, differ = math.inf, 0
    for _ in range(repeats):
        t = time.perf_counter()
        out = plan.execute(c)
        best = min(best, time.perf_counter() - t)
        differ += int(not np.array_equal(out.view(np.uint8), first.view(np.uint8)))
    return best, differ


def rows_for(n: int, far_k: float, repeats: int, dtype: str = "float32") -> tuple[list[tuple], tuple]:
    """The first table's rows ``(n, label, wall s, differing runs)`` and the parts
    ``(n, K, one-thread s, FFT+deconvolution 1 thread, 2 threads, spreading 1 thread)``."""
    ff = FarField(n, spectra.StepSpectrum(1.0).power, far_k, dtype=dtype)
    rng = np.random.default_rng(0)
    x, y = (np.ascontiguousarray(2 * np.pi * rng.random(n) - np.pi, dtype=ff.dtype) for _ in range(2))
    c = np.exp(1j * 2 * np.pi * rng.random(n)).astype(farfield.DTYPES[dtype])
    rows = []
    for label, threads, opts in CONFIGS:
        wall, differ = _executions(_plan(ff, threads, **opts(n)), x, y, c, repeats)
        rows.append((n, label, wall, differ))
        print(rows[-1], flush=True)
    fft = [_executions(_plan(ff, t), x[:FEW], y[:FEW], c[:FEW], repeats)[0] for t in (1, 2)]
    one = rows[0][2]
    return rows, (n, ff.K, one, fft[0], fft[1], one - fft[0])


def main(argv=None) -> None:
    import finufft
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[65536, 262144, 1048576])
    ap.add_argument("--far-k", type=float, default=3.0, dest="far_k")
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--out", default="eval/results/synthesis")
    a = ap.parse_args(argv)
    if a.repeats < 2:
        ap.error(f"--repeats must be at least 2, got {a.repeats}")
    if any(n < FEW for n in a.sizes):
        ap.error(f"--sizes must be at least {FEW} points each, got {a.sizes}")
    load0 = os.getloadavg()[0]
    rows, parts = [], []
    for n in a.sizes:
        r, p = rows_for(n, a.far_k, a.repeats)
        rows += r
        parts.append(p)
    md = ["# The far field's type-1 transform: one thread or two", "",
          f"Machine: {describe()}: load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
          f"finufft {finufft.__version__}. Command: `python -m eval.experiments.type1_threads --sizes "
          f"{' '.join(map(str, a.sizes))} --far-k {a.far_k:g} --repeats {a.repeats}`. The plan of `FarField` "
          f"(far_k {a.far_k:g} nu_hex, float32, its tolerance and upsampling) on n uniform points; best wall "
          f"seconds of {a.repeats} executions; `differing runs` = executions whose structure factor differs "
          "in any bit from the first one's.", "",
          "| n | type 1 | wall s | differing runs |", "|---|---|---|---|"]
    md += [f"| {n} | {label} | {w:.4f} | {d} of {a.repeats} |" for n, label, w, d in rows]
    md += ["", f"The parts: the plan executed on {FEW} points is the FFT and the deconvolution (spreading "
           "negligible); the one-thread time less that is the spreading. `spreading on 1 thread + FFT on 2` "
           "is the sum of the two measured parts: what a type 1 that spreads on one thread and transforms on "
           "two would take. finufft has one thread count for both.", "",
           "| n | K | type 1, 1 thread (s) | FFT + deconvolution, 1 thread (s) | the same, 2 threads (s) "
           "| spreading, 1 thread (s) | spreading on 1 thread + FFT on 2 (s; / 1 thread) |",
           "|---|---|---|---|---|---|---|"]
    md += [f"| {n} | {K} | {one:.4f} | {f1:.4f} | {f2:.4f} | {sp:.4f} | {sp + f2:.4f} ({(sp + f2) / one:.2f}x) |"
           for n, K, one, f1, f2, sp in parts]
    md += ["", fp.markdown_line("none")]
    write_text(Path(a.out) / "type1_threads.md", "\n".join(md) + "\n")


if __name__ == "__main__":
    main()
