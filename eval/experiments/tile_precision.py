"""Does the far field's float32 transform cost the sampler's 65536-point tiles anything?

``python -m eval.experiments.tile_precision --out eval/results/tiles/precision_65536``

The 65536-point tiles are synthesized by the cell list plus the far field, whose transforms run
in float32 by default (``far_dtype``). Per precision this builds the base tiles (tile seeds
``--tile-seeds``) into its own tile cache, ``OUT/cells/cache_<dtype>``, with ``far_dtype`` set in
the synthesis profiles, then runs `eval.samplers.tile_size` at ``tile_points=65536`` on that cache
into ``OUT/<dtype>`` in a fresh process (renders of every tile seed with ``--seeds`` render
seeds), whose files are stamped with the precision. The tables' RDF
repair and stratification match a table of g_t and have no far field, so only the base tiles
differ. ``OUT/precision.md`` gives Δ = float64 − float32 in dB per cell, ± its standard error
over tile seeds (a tile seed is the unit of replication, as in the tile-size study).
"""
from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from bnsampler.atomic import write_text

from ..harness import fingerprint as fp
from ..harness.machine import describe

DTYPES = ("float32", "float64")
N = 65536


@contextmanager
def _precision(dtype: str, cache: Path):
    """The synthesis profiles' ``far_dtype`` and the tile cache set for the block, then restored."""
    from bnsampler.methods import common
    saved = ({k: p["far_dtype"] for k, p in common.PROFILES.items()}, common.DEFAULTS["far_dtype"],
             os.environ.get("BNSAMPLER_CACHE"))
    try:
        for p in common.PROFILES.values():
            p["far_dtype"] = dtype
        common.DEFAULTS["far_dtype"] = dtype
        os.environ["BNSAMPLER_CACHE"] = str(cache)
        yield
    finally:
        for k, v in saved[0].items():
            common.PROFILES[k]["far_dtype"] = v
        common.DEFAULTS["far_dtype"] = saved[1]
        if saved[2] is None:
            os.environ.pop("BNSAMPLER_CACHE", None)
        else:
            os.environ["BNSAMPLER_CACHE"] = saved[2]


def restamp(folder: Path, old: str, new: str) -> None:
    """Replace the fingerprint value ``old`` by ``new`` in the tile-size files under ``folder``
    (its tiles.md, tiles.csv and run.json), which its own process stamped with the defaults."""
    for name in ("tiles.md", "tiles.csv", "run.json"):
        path = folder / name
        text = path.read_text()
        if old not in text:
            raise RuntimeError(f"{path} does not carry the fingerprint {old!r}")
        write_text(path, text.replace(old, new))


def _base_patterns(patterns) -> list[str]:
    from bnsampler.stratify import split_pattern
    return sorted({split_pattern(p)[0] for p in patterns})


def _build_tiles(dtype: str, patterns, tile_seeds) -> list[dict]:
    from bnsampler.tiles import load_tile
    rows = []
    for pattern in _base_patterns(patterns):
        for s in tile_seeds:
            _pts, meta = load_tile(pattern, N, s, with_metadata=True)
            syn = meta["synthesis"]
            if syn.get("far_dtype") != dtype:
                raise RuntimeError(f"tile {pattern} seed {s} was made with far_dtype {syn.get('far_dtype')}, not {dtype}")
            rows.append({"pattern": pattern, "seed": s, "seconds": meta["seconds"],
                         "route": syn["route"], "far_dtype": syn["far_dtype"]})
            print(dtype, rows[-1], flush=True)
    return rows


def _cells(path: Path) -> dict:
    with open(path, newline="") as f:
        return {(r["pattern"], r["case"], int(r["spp"])): [float(x) for x in r["psnr_tile_seed_means"].split()]
                for r in csv.DictReader(f)}


def compare(a: dict, b: dict) -> list[tuple]:
    """Rows ``(pattern, case, spp, mean_a, mean_b, Δ = b − a, SE)`` over the cells of both
    (SE: `eval.samplers.tile_size.delta_se`).

    >>> compare({("s", "z", 16): [1.0, 3.0]}, {("s", "z", 16): [2.0, 4.0]})[0][-2:]
    (1.0, 1.4142135623730951)
    """
    from ..samplers.tile_size import delta_se
    rows = []
    for key in a:
        if key in b:
            x, y = np.asarray(a[key]), np.asarray(b[key])
            rows.append((*key, float(x.mean()), float(y.mean()), float(y.mean() - x.mean()), delta_se(x, y)))
    return rows


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m eval.experiments.tile_precision", description=__doc__.split("\n")[0])
    ap.add_argument("--patterns", nargs="+", default=["step", "single-peak"])
    ap.add_argument("--cases", nargs="+", default=["zoneplate"])
    ap.add_argument("--spp", nargs="+", type=int, default=[16, 64])
    ap.add_argument("--tile-seeds", nargs="+", type=int, default=[0, 1, 2, 3])
    ap.add_argument("--seeds", type=int, default=8, help="render seeds per tile")
    ap.add_argument("--out", type=Path, default=Path("eval/results/tiles/precision_65536"))
    return ap


def main(argv=None) -> str:
    from ..samplers import tile_size
    a = build_parser().parse_args(argv)
    builds = {}
    t0 = time.perf_counter()
    from bnsampler.methods import common
    kw = tile_size.stamp([N], a.patterns)
    for dtype in DTYPES:
        cache = a.out / "cells" / f"cache_{dtype}"
        with _precision(dtype, cache):
            builds[dtype] = _build_tiles(dtype, a.patterns, a.tile_seeds)
        # a fresh process per precision: the sampler keeps its tables in memory once loaded
        subprocess.run([sys.executable, "-m", "eval", "tile-size", "--tiles", str(N), "--patterns", *a.patterns,
                        "--cases", *a.cases, "--spp", *map(str, a.spp), "--tile-seeds", *map(str, a.tile_seeds),
                        "--seeds", str(a.seeds), "--no-build", "--out", str(a.out / dtype)],
                       env={**os.environ, "BNSAMPLER_CACHE": str(cache)}, check=True)
        if dtype != common.DEFAULTS["far_dtype"]:
            marked = {**kw, "deliberate": {**kw["deliberate"], "synthesis": f"far_dtype={dtype}"}}
            restamp(a.out / dtype, fp.fingerprint(**kw), fp.fingerprint(**marked))
    rows = compare(*(_cells(a.out / d / "tiles.csv") for d in DTYPES))
    cmd = ("python -m eval.experiments.tile_precision --patterns " + " ".join(a.patterns) + " --cases "
           + " ".join(a.cases) + " --spp " + " ".join(map(str, a.spp)) + " --tile-seeds "
           + " ".join(map(str, a.tile_seeds)) + f" --seeds {a.seeds} --out {a.out}")
    md = [f"# The far field's transform precision in the {N}-point sampler tiles", "",
          f"Machine: {describe()}. Command: `{cmd}`; {time.perf_counter() - t0:.0f} s wall. "
          f"Per precision the base tiles (cell list plus far field, the default route at {N} points) "
          "are synthesized with that `far_dtype` into their own cache, then the tile-size study renders them "
          f"([float32](float32/tiles.md), [float64](float64/tiles.md)). Mean PSNR (dB) over "
          f"{len(a.tile_seeds)} tile seeds x {a.seeds} render seeds; Δ = float64 − float32 ± its standard error "
          "over the tile seeds' means.", "",
          "| pattern | case | spp | float32 | float64 | Δ dB |", "|---|---|---|---|---|---|"]
    md += [f"| {p} | {c} | {s} | {x:.2f} | {y:.2f} | {d:+.2f} ± {se:.2f} |" for p, c, s, x, y, d, se in rows]
    md += ["", "Base tiles: the synthesis's wall seconds per tile seed (from each tile's metadata).", "",
           "| pattern | far_dtype | seconds per tile seed |", "|---|---|---|"]
    for dtype in DTYPES:
        for pattern in _base_patterns(a.patterns):
            secs = [r["seconds"] for r in builds[dtype] if r["pattern"] == pattern]
            md.append(f"| {pattern} | {dtype} | {' / '.join(f'{x:.1f}' for x in secs)} |")
    kw["deliberate"] = {**kw["deliberate"], "synthesis": "far_dtype=float32/float64"}
    write_text(a.out / "precision.md", fp.stamp_markdown("\n".join(md), **kw))
    print("\n".join(md))
    return str(a.out / "precision.md")


if __name__ == "__main__":
    main()
