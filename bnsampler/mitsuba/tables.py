"""Balanced tables: the ``bluenoise`` sampler's image-plane offsets for one sample count.

A *balanced table* is a tile of ``n = spp * k**2`` points balanced to exactly ``spp`` points in
each pixel of a ``k x k`` block and RDF-repaired (`mapping.balance_tile`), stored as the in-pixel
offsets ``(k * k, spp, 2)``. Building one costs seconds (a synthesis for tile sizes that are not
shipped, the balancing, the repair), so `balanced_table` looks in order in

1. this process's memory;
2. the shipped tables (``bnsampler/data/balanced``: ``SHIPPED_PATTERNS`` (step, single-peak and
   step-mj), tile seed 0, the default tile size, ``SHIPPED_SPP`` sample counts; rebuilt by
   ``python -m eval make-tiles --balanced``; the tables of 4096-point tiles are
   shipped too);
3. the cache directory (`bnsampler.tiles.cache_dir`);

and otherwise builds it with `build_table` (the one builder; extend it there) and caches it.
A table built there, at first use, repairs the balancing on a cell list above
`FIRST_USE_ALL_PAIRS_UP_TO` points from `FIRST_USE_CUT_FROM_SPP` samples per pixel
(`first_use_repair_r_cut`): a second instead of ten at 16384 points, at the Omega of the
all-pairs repair there; at fewer samples per pixel the balancing moves more points and the
cut-off repair measured a higher Omega, so those keep all pairs (eval/results/bench_sampler.md,
first use).
Every file is checked on read (format, version, pattern, n, spp); a mismatch is rebuilt, never
used. A table's metadata records the SHA-256 of its source tile (`points_digest`), so a shipped
table can be checked against the shipped tile it was built from.
"""
from __future__ import annotations

import hashlib
import math
import os
import threading
from pathlib import Path

import numpy as np

from .. import patterns
from ..errors import BNSamplerError
from ..pointset import PointSetError, load_points, save_points
from ..stratify import split_pattern, stratify_block
from ..tiles import cache_dir, load_tile
from .mapping import DEFAULT_TILE_POINTS, MappingError, balance_tile, tile_side

__all__ = ["TableError", "TABLE_VERSION", "SHIPPED_SPP", "SHIPPED_PATTERNS", "shipped_dir", "table_name",
           "points_digest", "build_table", "save_table", "read_table", "balanced_table",
           "FIRST_USE_R_CUT", "FIRST_USE_ALL_PAIRS_UP_TO", "FIRST_USE_CUT_FROM_SPP", "first_use_repair_r_cut"]

#: Bump when the balancing changes: cached and shipped tables of another version are rebuilt.
TABLE_VERSION = 1
#: Sample counts and patterns whose tables (tile seed 0, ``DEFAULT_TILE_POINTS``) are shipped.
SHIPPED_SPP = (1, 2, 4, 8, 16, 32, 64, 128)
SHIPPED_PATTERNS = ("step", "single-peak", "step-mj")
shipped_dir = Path(__file__).resolve().parent.parent / "data" / "balanced"
#: A table built at first use repairs the balancing's RDF on [0, FIRST_USE_R_CUT d_hex] (cell
#: list) above FIRST_USE_ALL_PAIRS_UP_TO points and from FIRST_USE_CUT_FROM_SPP samples per
#: pixel, elsewhere on all pairs (as the shipped tables).
FIRST_USE_R_CUT = 12.0
FIRST_USE_ALL_PAIRS_UP_TO = 4096
FIRST_USE_CUT_FROM_SPP = 256

_TABLES: dict[tuple, tuple[np.ndarray, int, dict]] = {}
_LOCK = threading.Lock()


class TableError(BNSamplerError):
    """A balanced table cannot be made for these parameters; the message names the parameter."""


def table_name(pattern: str, n: int, tile_seed: int, spp: int) -> str:
    """File name of a balanced table (the same in the shipped folder and in the cache)."""
    return f"balanced-{pattern}-n{n}-s{tile_seed}-spp{spp}-v{TABLE_VERSION}.npz"


def points_digest(points: np.ndarray) -> str:
    """SHA-256 (hex) of a point set as float64, C order: identifies a table's source tile."""
    return hashlib.sha256(np.ascontiguousarray(points, dtype=np.float64).tobytes()).hexdigest()


def first_use_repair_r_cut(n: int, spp: int) -> float | None:
    """The balancing repair's cut-off (d_hex) of a table built at first use; None: all pairs.

    Where it does not cut, the shipped tables' range (`bounded_cost_r_cut`: all pairs up to
    18432 points).

    >>> [first_use_repair_r_cut(n, s) for n, s in ((4096, 256), (16384, 256), (16384, 100), (65536, 16))]
    [None, 12.0, None, 6.0]
    """
    from ..methods.common import bounded_cost_r_cut
    if n <= FIRST_USE_ALL_PAIRS_UP_TO or spp < FIRST_USE_CUT_FROM_SPP:
        return bounded_cost_r_cut(n)
    return FIRST_USE_R_CUT


def build_table(points: np.ndarray, spp: int, *, tile_seed: int = 0, strata: int | None = None,
                repair_r_cut="bounded") -> tuple[np.ndarray, int, dict]:
    """Balance a tile of ``spp * k**2`` points for ``spp``: ``(offsets (k*k, spp, 2), k, metadata)``.

    The builder every table comes from (shipped, cached or in memory): `mapping.balance_tile`
    with the sampler's settings (candidates in the 8 neighbouring pixels, 60 repair iterations,
    in-pixel order shuffled with ``tile_seed``); with ``strata`` (0: N-rooks, ``<pattern>-nrooks``;
    ``m``: ``<pattern>-strata<m>``; ``"mj"``: ``<pattern>-mj``) every pixel is then stratified
    (`bnsampler.stratify`). ``repair_r_cut``: the balancing repair's range (the ``r_cut`` of
    `mapping.repair_rdf`; its default is the shipped tables').
    ``metadata`` holds ``info`` (what moved, the repair's energies and cut-off), ``k``, ``n``,
    ``spp``, ``tile_seed``, ``version`` and ``source_sha256``.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    k = math.isqrt(n // spp) if n >= spp else 0
    if k < 1 or spp * k * k != n:
        raise TableError(f"tile: {n} points do not make spp*k^2 for sample_count={spp}")
    off, info = balance_tile(pts, spp, k, shuffle_seed=tile_seed, repair_r_cut=repair_r_cut)
    if repair_r_cut != "bounded":
        info["repair_r_cut"] = repair_r_cut
    if strata is not None:
        off, info["stratify"] = stratify_block(off, k, strata=strata or None)
    meta = {"version": TABLE_VERSION, "spp": spp, "k": k, "n": n, "tile_seed": tile_seed,
            "source_sha256": points_digest(pts), "info": info}
    return off, k, meta


def save_table(path: str | os.PathLike, offsets: np.ndarray, metadata: dict) -> Path:
    """Write a table atomically as a point set: the ``k x k`` block of film points in [0, 1)^2."""
    kk, spp, _ = offsets.shape
    k = math.isqrt(kk)
    cells = np.arange(kk)
    block = (offsets + np.stack([cells % k, cells // k], 1)[:, None, :]).reshape(-1, 2) / k
    return save_points(path, np.minimum(block, np.nextafter(1.0, 0.0)), metadata=metadata)


def read_table(path: str | os.PathLike, *, n: int, spp: int, pattern: str | None = None
               ) -> tuple[np.ndarray, dict] | None:
    """``(offsets, metadata)`` of a table file if it is valid and matches; else ``None``."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        block, meta = load_points(path)
    except PointSetError:
        return None
    k = math.isqrt(n // spp)
    if (len(block) != n or meta.get("version") != TABLE_VERSION or meta.get("spp") != spp
            or meta.get("k") != k or (pattern is not None and meta.get("pattern", pattern) != pattern)):
        return None
    off = block.reshape(k * k, spp, 2) * k
    off -= np.floor(off)
    return off, meta


def _file_table(tile_file: str, spp: int):
    try:
        pts, _meta = load_points(tile_file)
    except PointSetError as exc:
        raise TableError(f"tile_file: {exc}") from None
    n = len(pts)
    k = math.isqrt(n // spp) if n >= spp else 0
    if k < 1 or spp * k * k != n:
        lo = max(1, math.isqrt(n // spp) if n >= spp else 1)
        raise TableError(
            f"tile_file {tile_file!r} has {n} points; for sample_count={spp} a tile needs spp*k^2 "
            f"points for a whole number k of pixels per side, e.g. {spp * lo * lo} (k={lo}) or "
            f"{spp * (lo + 1) ** 2} (k={lo + 1})" + (" (it has fewer points than spp)" if n < spp else ""))
    return pts


def balanced_table(*, spp: int, pattern: str, tile_file: str = "", tile_points: int = DEFAULT_TILE_POINTS,
                   tile_seed: int = 0, use_shipped: bool = True) -> tuple[np.ndarray, int, dict]:
    """``(offsets (k*k, spp, 2) float64, k, info)`` for a pattern or a tile file (see the module).

    ``use_shipped=False`` skips the shipped tables (to measure or rebuild them).
    """
    base, strata = split_pattern(pattern) if not tile_file else (pattern, None)
    if tile_file:
        pts = _file_table(tile_file, spp)
        n = len(pts)
        key = ("file", os.path.abspath(tile_file), os.path.getmtime(tile_file), spp)
    else:
        if isinstance(strata, int) and strata and spp % strata:
            raise TableError(f"pattern {pattern!r}: sample_count must be divisible by {strata}, got {spp}")
        try:
            k = tile_side(spp, tile_points)
        except MappingError as exc:
            raise TableError(str(exc)) from None
        n = spp * k * k
        if n > patterns.MAX_N:
            raise TableError(f"sample_count={spp} needs a tile of {n} points, more than the tile store's "
                             f"limit of {patterns.MAX_N}; lower tile_points or sample_count")
        key = ("pattern", pattern, n, tile_seed, spp, use_shipped)
        pts = None
    with _LOCK:
        if key in _TABLES:
            return _TABLES[key]
    name = table_name(pattern, n, tile_seed, spp) if pts is None else None
    off = meta = None
    if name is not None:
        for d in ((shipped_dir,) if use_shipped else ()) + (cache_dir(),):
            got = read_table(d / name, n=n, spp=spp, pattern=pattern)
            if got is not None:
                off, meta = got
                break
    if off is None:
        if pts is None:
            # Checked only now: the registry imports every pattern module (seconds), which a
            # shipped or cached table does not need.
            try:
                patterns.get_pattern(base)
            except patterns.PatternError as exc:
                raise TableError(f"pattern: {exc} (or one followed by '-nrooks' or '-strata<m>')") from None
            pts = load_tile(base, n, seed=tile_seed)
        off, _k, meta = build_table(pts, spp, tile_seed=tile_seed, strata=strata,
                                    repair_r_cut=first_use_repair_r_cut(n, spp))
        if name is not None:
            meta["pattern"] = pattern
            save_table(cache_dir() / name, off, meta)
    k = math.isqrt(n // spp)
    out = (off, k, dict(meta.get("info", {}), k=k, n=n, source=pattern if name else tile_file))
    with _LOCK:
        _TABLES[key] = out
    return out


def build_shipped(out: str | os.PathLike = shipped_dir, *, pattern_names=SHIPPED_PATTERNS, spps=SHIPPED_SPP,
                  force: bool = False, log=None) -> list[Path]:
    """Build the shipped tables (tile seed 0, default tile size) into ``out``; return the paths.

    The source tiles come from `bnsampler.tiles.load_tile` (shipped, cached or synthesized, never
    written to the cache here); existing valid tables are kept unless ``force``.
    """
    import time

    out = Path(out)
    paths = []
    for pattern in pattern_names:
        base, strata = split_pattern(pattern)
        patterns.get_pattern(base)
        for spp in spps:
            k = tile_side(spp)
            n = spp * k * k
            path = out / table_name(pattern, n, 0, spp)
            if not force and read_table(path, n=n, spp=spp, pattern=pattern) is not None:
                paths.append(path)
                continue
            t0 = time.perf_counter()
            off, _k, meta = build_table(load_tile(base, n, seed=0, cache=False), spp, strata=strata)
            meta["pattern"] = pattern
            meta["seconds"] = round(time.perf_counter() - t0, 2)
            paths.append(save_table(path, off, meta))
            if log is not None:
                log(f"{path.name}: {meta['seconds']:.1f} s ({meta['info']['moved']} of {n} points moved)")
    return paths
