"""The finishing route: the cold end of the schedule by a route that sees every pair distance.

    python -m eval finish [--sizes 16384 65536] [--seeds 3] [--out DIR]

Per n, step sets of the fast profile by: the default route, and the cheaper routes finished from
T = 0.01 by all pairs (``finish="pairs"``) or by the far field out to 12 nu_hex (``finish="far"``,
`bnsampler.methods.common.FINISHES`). Each (n, configuration, seed) runs in a fresh subprocess
(`eval.bench.bench_scaling.child`): wall and CPU seconds, peak resident memory, nu_eff, Omega and
where Omega's integral sits (`eval.bench.bench_scaling.omega_bands`), and the mean periodogram
power below nu0 / 2. Each run is cached under OUT/cells and runs again once the code's route at
its n differs from the one it recorded.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bnsampler.atomic import write_text

from ..bench.bench_scaling import OMEGA_BANDS, cached_child
from ..harness import commandline
from ..harness import fingerprint as fp
from ..harness.machine import describe

_FAR3 = dict(far_field="nufft", far_k=3.0)
#: n -> [(label, synthesis options)]; "default" is the route ``r_cut="auto"`` takes at that n
CONFIGS = {
    16384: [("default", {}),
            ("cells 6 + far 3, finished by all pairs", dict(_FAR3, r_cut=6.0, finish="pairs"))],
    65536: [("default", {}),
            ("cells 6 + far 3, finished by far 12", dict(_FAR3, r_cut=6.0, finish="far")),
            ("cells 12 + far 3, finished by far 12", dict(_FAR3, r_cut=12.0, finish="far"))],
    262144: [("default", {}),
             ("cells 6 + far 3, finished by far 12", dict(_FAR3, r_cut=6.0, finish="far"))],
}
#: n -> the most seeds run there (the far field out to 12 nu_hex holds about 4 GB at 262144 points)
MAX_SEEDS = {262144: 1}


def _cell(out: Path, n: int, label: str, opts: dict, seed: int) -> dict:
    key = label.replace(" ", "_").replace(",", "").replace("+", "")
    return cached_child(out / "cells" / f"finish-n{n}-{key}-s{seed}.json", n, opts, seed, n, label)


def _row(n: int, label: str, recs: list[dict]) -> str:
    def mean(key):
        return float(np.mean([r[key] for r in recs]))
    om = [r["omega"] for r in recs]
    sd = float(np.std(om, ddof=1)) if len(om) > 1 else 0.0
    bands = " / ".join(f"{b:.2f}" for b in np.mean([r["omega_bands"] for r in recs], axis=0))
    fe = [r["far_evaluations"] for r in recs if r.get("far_evaluations") is not None]
    far = f"{np.mean(fe):.0f}" if fe else "–"
    load = f"{min(r['load_before'][0] for r in recs):.1f}–{max(r['load_after'][0] for r in recs):.1f}"
    rss = max(r["peak_rss_mib"] for r in recs)
    return (f"| {n} | {label} | {recs[0]['route']} | {len(recs)} | {mean('cpu'):.1f} | {mean('seconds'):.1f} | "
            f"{mean('iterations'):.0f} | {far} | {mean('nu_eff'):.3f} | {np.mean(om):.4f}{f' ± {sd:.4f}' if len(om) > 1 else ''} | {bands} | "
            f"{mean('low_power'):.2e} | {rss:.0f} | {load} |")


def build_parser() -> argparse.ArgumentParser:
    """The command's options."""
    ap = commandline.parser("finish", __doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=sorted(CONFIGS), choices=sorted(CONFIGS),
                    help="point counts (default: %(default)s)")
    ap.add_argument("--seeds", type=int, default=3, help="synthesis seeds per configuration (default: 3)")
    ap.add_argument("--only", nargs="*", help="run only these configuration labels")
    ap.add_argument("--out", default="eval/results/synthesis", help="output directory (default: %(default)s)")
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    out = Path(a.out)
    bands = " / ".join(f"[{x:g}, {y:g})" for x, y in zip(OMEGA_BANDS[:-1], OMEGA_BANDS[1:]))
    md = ["# Finishing the synthesis by a route that sees every pair distance (step, fast profile)", "",
          f"Command: `python -m eval finish --sizes {' '.join(map(str, a.sizes))} --seeds {a.seeds}`. "
          f"Machine: {describe()} (1-minute load average over the row's runs in the table). "
          "Each set in a fresh process; CPU s and wall s are the synthesis's (both threads), means over the "
          "seeds; Omega is the mean ± standard deviation of the sets' own Omega (one set: its Omega); `Omega bands` = the share "
          f"of Omega's integral over its ring in the bands {bands} nu_hex; `low P` = mean periodogram "
          "power over 0 < |k| < nu0/2; RSS = the largest peak resident memory of the row's processes. "
          "`finished by all pairs` / `far 12`: the options' route down to T = 0.01, then all pairs / the "
          "far field out to 12 nu_hex on the same cut-off from there to the end of the schedule.", "",
          "| n | configuration | route | sets | CPU s | wall s | iterations | far evals | nu_eff | Omega | "
          "Omega bands | low P | RSS MiB | load |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    sizes = []
    for n in a.sizes:
        for label, opts in CONFIGS[n]:
            if a.only and label not in a.only:
                continue
            recs = [_cell(out, n, label, opts, s) for s in range(min(a.seeds, MAX_SEEDS.get(n, a.seeds)))]
            md.append(_row(n, label, recs))
            sizes.append(n)
            print(md[-1], flush=True)
    md += ["", fp.markdown_line("synthesis", sizes=sorted(set(sizes)))]
    write_text(out / "finish.md", "\n".join(md) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
