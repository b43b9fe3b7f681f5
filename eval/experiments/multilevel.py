"""``python -m eval multilevel``: large step sets by a multilevel schedule (experiment, not in the library).

``python -m eval multilevel [--sizes 65536 262144] [--base 4096] [--seeds 0]
[--schedules 0.1:80 0.05:80 0.02:40] [--out eval/results/synthesis]``

Beyond ``ALL_PAIRS_UP_TO`` points the fast profile sees the pairs within 6 d_hex and the
spectrum up to 3 nu_hex, so the large-scale density of a set is only partly controlled (its Omega
is several times the all-pairs one). This tries one route that keeps the cost per iteration
linear: synthesize the step set at ``base`` points (where ``r_cut="auto"`` keeps the all-pairs
quality), then repeatedly *upsample* (every point becomes four, at a quarter of the new spacing
around it in a random orientation) and *refine* at four times the points with the default route
at that size (`bnsampler.synthesis.synthesize` from that
start, at a low start temperature ``T`` and an iteration cap ``M``: each ``--schedules`` entry
``T:M`` is one run), until the wanted size. The large-scale
structure is inherited from the coarse level; the descent only has to fix the scales
within its reach.

For each size and seed, against the fast profile's own run (``default``, `bnsampler.tiles.build_tile`,
from a random start): nu_eff and Omega (`bnsampler.analysis.statistics`),
the CPU seconds of the synthesis (both threads counted; the multilevel's includes every level)
and the iterations. Writes ``OUT/multilevel.md`` and ``OUT/multilevel.json``.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from bnsampler.atomic import write_text

from ..harness import commandline
from ..harness.machine import load_average

__all__ = ["upsample", "multilevel", "build_parser", "main"]

DEFAULT_OUT = Path("eval/results/synthesis")


def upsample(points: np.ndarray, seed: int) -> np.ndarray:
    """Four points around each one, at a quarter of the new mean spacing, in a random orientation."""
    rng = np.random.default_rng(seed)
    n = len(points)
    a = 0.25 / math.sqrt(4 * n)  # a quarter of the spacing of 4n points (in units of the torus)
    theta = rng.random(n) * (np.pi / 2)
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * (a / math.sqrt(2.0))
    c, s = np.cos(theta), np.sin(theta)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (n, 2, 2)
    kids = points[:, None, :] + np.einsum("nij,kj->nki", rot, corners)
    return (kids.reshape(-1, 2)) % 1.0


def multilevel(n: int, base: int, seed: int, *, t_start: float, max_iterations: int) -> tuple[np.ndarray, dict]:
    """The step set of ``n`` points from ``base`` points by upsample-and-refine levels."""
    from bnsampler import spectra
    from bnsampler.synthesis import synthesize
    from bnsampler.tiles import build_tile
    levels = round(math.log(n / base, 4))
    if base * 4 ** levels != n:
        raise ValueError(f"sizes: n={n} must be base * 4^k (base {base})")
    c0 = time.process_time()
    pts, meta = build_tile("step", base, seed)
    its = [int(meta["iterations"])]
    target = spectra.get_spectrum("step")
    m = base
    for lev in range(levels):
        m *= 4
        res = synthesize(target, m, seed=seed, init=upsample(pts, seed + 1000 * lev), profile="fast",
                         t_start=t_start, max_iterations=max_iterations)
        pts = res.points
        its.append(int(res.iterations))
    return pts, {"cpu_s": round(time.process_time() - c0, 1), "iterations": its}


def build_parser() -> argparse.ArgumentParser:
    """The command's options."""
    ap = commandline.parser("multilevel", __doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[65536, 262144],
                    help="point counts of the sets, each base * 4^k (default: %(default)s)")
    ap.add_argument("--base", type=int, default=4096, help="points of the coarsest level")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="synthesis seeds (default: %(default)s)")
    ap.add_argument("--schedules", nargs="+", default=["0.1:80", "0.05:80", "0.02:40"],
                    help="refinement schedules T:M (start temperature, iteration cap of each level)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the default-route runs")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory (default: %(default)s)")
    return ap


def main(argv: list[str] | None = None) -> int:
    import sys

    from bnsampler.analysis import statistics
    from bnsampler.tiles import build_tile

    from ..harness.machine import describe
    ap = build_parser()
    a = ap.parse_args(argv)
    for n in a.sizes:
        levels = round(math.log(max(n, 1) / a.base, 4)) if n >= a.base else -1
        if levels < 1 or a.base * 4 ** levels != n:
            ap.error(f"--sizes: {n} must be --base ({a.base}) times 4, 16, 64, ...")
    for sch in a.schedules:
        try:
            t0, m = sch.split(":")
            ok = 0 < float(t0) <= 1 and int(m) >= 1
        except ValueError:
            ok = False
        if not ok:
            ap.error(f"--schedules: expected T:M with T in (0, 1] and M >= 1, got {sch!r}")
    given = argv if argv is not None else sys.argv[1:]
    run = {"command": "python -m eval " + " ".join(["multilevel"] + list(given)), "machine": describe(),
           "load_before": load_average(),
           "date": time.strftime("%Y-%m-%d %H:%M"), "rows": []}
    base_stats = statistics([build_tile("step", a.base, s)[0] for s in a.seeds])
    run["base"] = {"n": a.base, "nu_eff": base_stats["nu_eff"], "omega": base_stats["omega"]}
    print(json.dumps(run["base"]), flush=True)
    for n in a.sizes:
        for seed in a.seeds:
            routes = [] if a.no_baseline else ["default"]
            for route in routes + [f"multilevel T={sch}" for sch in a.schedules]:
                if route == "default":
                    c0 = time.process_time()
                    pts, meta = build_tile("step", n, seed)
                    info = {"cpu_s": round(time.process_time() - c0, 1), "iterations": [int(meta["iterations"])]}
                else:
                    t_start, max_it = route.split("=")[1].split(":")
                    pts, info = multilevel(n, a.base, seed, t_start=float(t_start), max_iterations=int(max_it))
                st = statistics(pts)
                row = {"n": n, "seed": seed, "route": route, "nu_eff": st["nu_eff"], "omega": st["omega"], **info}
                run["rows"].append(row)
                print(json.dumps(row), flush=True)
    run["load_after"] = load_average()
    a.out.mkdir(parents=True, exist_ok=True)
    from ..harness import fingerprint as fp
    stamp = {"scope": "synthesis", "sizes": [a.base, *a.sizes]}  # the default route at every level
    write_text(a.out / "multilevel.json", json.dumps(fp.stamp_json(run, **stamp), indent=1))
    b = run["base"]
    md = ["# Large step sets: the fast profile's default route against a multilevel schedule", "",
          f"`{run['command']}`", "",
          f"Machine: {run['machine']} (shared; load average {run['load_before']} before, {run['load_after']} after; "
          f"{run['date']}). CPU seconds of the synthesis (both threads; the multilevel's includes every level from "
          f"{a.base} points); iterations per level. The {a.base}-point set: nu_eff {b['nu_eff']:.3f}, "
          f"Omega {b['omega']:.4f}. Multilevel T=T0:M: each refinement from temperature T0, at most M "
          "iterations, with the fast profile's default route at that level's size (all pairs up to ALL_PAIRS_UP_TO points; beyond, "
          "the cell list at 6 d_hex and the far field to 3 nu_hex).", "",
          "| n | seed | route | nu_eff | Omega | CPU s | iterations |", "|---|---|---|---|---|---|---|"]
    for r in run["rows"]:
        md.append(f"| {r['n']} | {r['seed']} | {r['route']} | {r['nu_eff']:.3f} | {r['omega']:.4f} | {r['cpu_s']:.1f} | "
                  f"{' + '.join(map(str, r['iterations']))} |")
    write_text(a.out / "multilevel.md", fp.stamp_markdown("\n".join(md), **stamp))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
