"""Per-pixel projective stratification (N-rooks) of a balanced blue-noise block.

A *balanced block* is a ``k x k``-pixel tile whose pixel ``c`` holds exactly ``spp`` in-pixel
offsets, an array ``(k*k, spp, 2)`` in [0, 1)^2 (`bnsampler.mitsuba.mapping.balance_tile`). Its
blue-noise spectrum does not make the 1-D projections of a pixel's samples stratified, which is
what wins on axis-aligned hard edges (Mitsuba's ``multijitter``/``ldsampler``). This module

* measures it: `stratification_defect` (0 exactly when every pixel is ``m``-stratified on both
  axes);
* projects onto it: `project_strata` puts, per pixel and axis, the samples into ``m`` equal strata
  with exactly ``spp / m`` each (``m = spp``: N-rooks, one sample per stratum). The assignment of
  samples to strata is by rank (the sorted order), which is the minimum-cost assignment for any
  convex cost of the move (a monotone matching is optimal in 1-D); each sample then moves to the
  nearest position inside its stratum (the L2 projection), at least `INSET` inside;
* restores the spectrum: `stratify_block` runs the paper's RDF-matching descent (Sec. 4,
  Eq. 8-9; `bnsampler.synthesis.synthesize`) with the unconstrained block's own RDF as target
  and the projection as its ``constrain`` hook, so every iterate is exactly stratified.

``m`` is the constraint-strength knob: ``m = 1`` leaves the block as it is, ``m = spp`` is
N-rooks; `project_multijitter` goes one step further (multi-jittered). ``placement`` says how a
sample enters its stratum: ``"clamp"`` (the sampler's tables) or ``"reflect"`` (compared at the sampler's
tile in eval/results/tiles/placement_16384/placement.md; the tables clamp). The measured trade-off (nu_eff,
Omega, rendered PSNR) is in eval/results/nrooks/.
"""
from __future__ import annotations

import math
import re

import numpy as np

from .errors import BNSamplerError

__all__ = ["StratifyError", "NROOKS_SUFFIX", "split_pattern", "INSET", "DEFAULT_ITERATIONS", "DEFAULT_TEMPERATURE", "stratum_counts",
           "stratification_defect", "project_strata", "block_points", "block_offsets", "stratify_block",
           "valid_strata", "MJ_SUFFIX", "jitter_grid", "jitter_counts", "project_multijitter"]

#: Least distance (in pixels) of a projected sample from its stratum's edges: float32 arithmetic
#: on ``pixel + offset`` and the sampler's ``1 - x`` flips must not move it to the next stratum.
INSET = 2.0 ** -16
#: RDF-repair schedule of `stratify_block` (chosen by `python -m eval nrooks --sections routes`,
#: eval/results/nrooks/routes.md). The sampler caches tables by name: changing these (or the
#: projections) must bump `bnsampler.mitsuba.tables.TABLE_VERSION`.
DEFAULT_ITERATIONS = 200
DEFAULT_TEMPERATURE = 0.2


#: Sampler pattern names: ``"<pattern>-nrooks"`` (``step-nrooks``, ``single-peak-nrooks``, ...) is
#: the balanced block of ``<pattern>`` made N-rooks in every pixel by `stratify_block`;
#: ``"<pattern>-strata<m>"`` the same with ``m`` strata per axis (the knob; ``m`` divides spp);
#: ``"<pattern>-mj"`` multi-jittered: N-rooks and one sample in each cell of an ``a x b`` grid.
NROOKS_SUFFIX = "-nrooks"
MJ_SUFFIX = "-mj"
_STRATA = re.compile(r"(.+)-strata([1-9][0-9]*)")


class StratifyError(BNSamplerError):
    """Invalid stratification parameter; the message names it and the valid range."""


def split_pattern(name: str) -> tuple[str, int | str | None]:
    """``(base pattern, strata)`` of a sampler pattern name: strata ``None`` (not stratified),
    ``0`` (N-rooks: ``m = spp``), ``m``, or ``"mj"`` (multi-jittered); see `stratify_block`.

    >>> split_pattern("step-nrooks"), split_pattern("step-strata4"), split_pattern("single-peak")
    (('step', 0), ('step', 4), ('single-peak', None))
    >>> split_pattern("step-mj")
    ('step', 'mj')
    """
    if not isinstance(name, str):
        return name, None
    if name.endswith(MJ_SUFFIX) and len(name) > len(MJ_SUFFIX):
        return name[:-len(MJ_SUFFIX)], "mj"
    if name.endswith(NROOKS_SUFFIX) and len(name) > len(NROOKS_SUFFIX):
        return name[:-len(NROOKS_SUFFIX)], 0
    hit = _STRATA.fullmatch(name)
    if hit:
        return hit.group(1), int(hit.group(2))
    return name, None


def _check_offsets(offsets) -> np.ndarray:
    off = np.asarray(offsets, dtype=np.float64)
    if off.ndim != 3 or off.shape[2] != 2 or off.shape[1] < 1 or off.shape[0] < 1:
        raise StratifyError(f"offsets must have shape (pixels, spp, 2), got {off.shape}")
    if not np.all(np.isfinite(off)):
        raise StratifyError("offsets must be finite")
    return off


def valid_strata(spp: int) -> list[int]:
    """The stratum counts ``m`` allowed for ``spp`` samples per pixel: the divisors of ``spp``.

    >>> valid_strata(16)
    [1, 2, 4, 8, 16]
    """
    return [m for m in range(1, spp + 1) if spp % m == 0]


def _check_strata(spp: int, strata) -> int:
    m = spp if strata is None else strata
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1 or spp % m:
        raise StratifyError(f"strata must be a divisor of spp={spp} (one of {valid_strata(spp)}), got {strata!r}")
    return int(m)


def stratum_counts(offsets, strata: int | None = None) -> np.ndarray:
    """Samples per stratum, ``(pixels, 2, m)``: pixel, axis (x, y), stratum ``floor(offset * m)``.

    >>> off = np.array([[[0.1, 0.6], [0.7, 0.2]]])   # one pixel, 2 samples
    >>> stratum_counts(off).tolist()
    [[[1, 1], [1, 1]]]
    """
    off = _check_offsets(offsets)
    P, spp, _ = off.shape
    m = _check_strata(spp, strata)
    s = np.clip((off * m).astype(np.int64), 0, m - 1)            # (P, spp, 2)
    idx = (np.arange(P)[:, None, None] * 2 + np.arange(2)[None, None, :]) * m + s
    return np.bincount(idx.reshape(-1), minlength=P * 2 * m).reshape(P, 2, m)


def stratification_defect(offsets, strata: int | None = None) -> float:
    """Fraction of the samples that sit in an over-full stratum (mean over pixels and both axes).

    Each of the ``m`` strata of an axis should hold ``spp / m`` samples; the defect is
    ``sum(max(count - spp/m, 0)) / spp`` averaged over pixels and axes: 0 exactly when every
    pixel is ``m``-stratified on both axes (N-rooks for ``m = spp``), 1 - 1/spp when all of a
    pixel's samples share one stratum. For i.i.d. uniform samples and ``m = spp`` it is about
    1/e = 0.37.

    >>> stratification_defect(np.array([[[0.1, 0.1], [0.2, 0.7]]]))   # x: both in stratum 0
    0.25
    """
    off = _check_offsets(offsets)
    spp = off.shape[1]
    m = _check_strata(spp, strata)
    c = stratum_counts(off, m)
    return float(np.maximum(c - spp // m, 0).sum(axis=2).mean() / spp)


def _place(v: np.ndarray, lo: np.ndarray, width: float, inset: float, placement: str) -> np.ndarray:
    """Put coordinates ``v`` into ``[lo, lo + width)``: clamp, or reflect at the edges (a triangle
    wave, which moves a sample that just crossed an edge back by as much, so samples do not pile
    up on the stratum edges)."""
    if placement == "reflect":
        t = np.mod((v - lo) / width, 2.0)
        v = lo + width * np.where(t > 1.0, 2.0 - t, t)
    elif placement != "clamp":
        raise StratifyError(f"placement must be 'clamp' or 'reflect', got {placement!r}")
    return np.clip(v, lo + inset, lo + width - inset)


def project_strata(offsets, strata: int | None = None, *, inset: float = INSET,
                   placement: str = "clamp") -> np.ndarray:
    """Nearest ``m``-stratified offsets: per pixel and axis, rank ``r`` goes to stratum ``r // (spp/m)``.

    Vectorised over pixels (one ``argsort`` per axis). Samples already in their stratum do not
    move; the others are clamped into it, ``inset`` inside its edges. The result is exactly
    stratified (`stratification_defect` 0) and in [0, 1)^2.

    >>> off = np.array([[[0.10, 0.3], [0.20, 0.9], [0.30, 0.1], [0.90, 0.6]]])
    >>> p = project_strata(off)
    >>> stratification_defect(p), p[0, :, 0].round(4).tolist()
    (0.0, [0.1, 0.25, 0.5, 0.9])
    """
    off = _check_offsets(offsets)
    P, spp, _ = off.shape
    m = _check_strata(spp, strata)
    if not 0 <= inset < 0.5 / m:
        raise StratifyError(f"inset must be in [0, {0.5 / m}) for {m} strata, got {inset!r}")
    out = off.copy()
    per = spp // m
    for a in range(2):  # two axes
        order = np.argsort(off[:, :, a], axis=1, kind="stable")
        rank = np.empty_like(order)
        np.put_along_axis(rank, order, np.arange(spp)[None, :].repeat(P, 0), axis=1)
        lo = (rank // per) / m
        out[:, :, a] = _place(off[:, :, a], lo, 1.0 / m, inset, placement)
    return out


def jitter_grid(spp: int) -> tuple[int, int]:
    """``(a, b)``: columns and rows of the multi-jitter grid, ``a * b = spp``, ``a >= b`` closest to square.

    >>> [jitter_grid(s) for s in (1, 2, 16, 32, 64, 128)]
    [(1, 1), (2, 1), (4, 4), (8, 4), (8, 8), (16, 8)]
    """
    a = next(d for d in range(math.isqrt(spp), spp + 1) if spp % d == 0 and d * d >= spp)
    return a, spp // a


def jitter_counts(offsets) -> np.ndarray:
    """Samples per cell of the `jitter_grid`, ``(pixels, b, a)`` (multi-jittered: all ones)."""
    off = _check_offsets(offsets)
    P, spp, _ = off.shape
    a, b = jitter_grid(spp)
    cx = np.clip((off[:, :, 0] * a).astype(np.int64), 0, a - 1)
    cy = np.clip((off[:, :, 1] * b).astype(np.int64), 0, b - 1)
    idx = (np.arange(P)[:, None] * b + cy) * a + cx
    return np.bincount(idx.reshape(-1), minlength=P * a * b).reshape(P, b, a)


def _rank_in_groups(group: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Per row: the rank of ``value`` among the entries of the same integer ``group``, groups in order
    (so ``group * size + rank`` is the position in the sorted order when every group has ``size``)."""
    order = np.argsort(group + np.clip(value, 0.0, np.nextafter(1.0, 0.0)), axis=1, kind="stable")
    pos = np.empty_like(order)
    np.put_along_axis(pos, order, np.arange(order.shape[1])[None, :].repeat(order.shape[0], 0), axis=1)
    return pos


def project_multijitter(offsets, *, inset: float = INSET, placement: str = "clamp") -> np.ndarray:
    """Nearest multi-jittered offsets (a heuristic projection, exact in its constraint).

    Multi-jittered (Chiu, Shirley & Wang 1994): N-rooks on both axes *and* one sample in each
    cell of the ``a x b`` `jitter_grid`. Per pixel: the x rank gives the x stratum and so the
    column (``rank // b``); within a column the y order gives the row; within a row the y order
    gives the y stratum among the row's ``a``; each sample is then clamped into its x and y
    strata (``inset`` inside), which puts it in its cell. Vectorised (sorts per pixel);
    idempotent on multi-jittered input. (The sampler's seed symmetries keep N-rooks and map the
    grid to itself, or, with a transpose and ``a != b``, to the ``b x a`` grid.)

    >>> p = project_multijitter(np.random.default_rng(1).random((3, 8, 2)))
    >>> bool((stratum_counts(p) == 1).all() and (jitter_counts(p) == 1).all())
    True
    """
    off = _check_offsets(offsets)
    P, spp, _ = off.shape
    if not 0 <= inset < 0.5 / spp:
        raise StratifyError(f"inset must be in [0, {0.5 / spp}) for {spp} strata, got {inset!r}")
    a, b = jitter_grid(spp)
    x, y = off[:, :, 0], off[:, :, 1]
    sx = _rank_in_groups(np.zeros_like(x), x)            # x stratum (N-rooks)
    col = sx // b
    row = _rank_in_groups(col.astype(np.float64), y) - col * b
    sy = row * a + (_rank_in_groups(row.astype(np.float64), y) - row * a)
    out = off.copy()
    out[:, :, 0] = _place(x, sx / spp, 1.0 / spp, inset, placement)
    out[:, :, 1] = _place(y, sy / spp, 1.0 / spp, inset, placement)
    return out


def block_points(offsets, k: int) -> np.ndarray:
    """Unit-torus points ``(k*k*spp, 2)`` of a balanced block, pixel ``c = y*k + x`` major."""
    off = _check_offsets(offsets)
    if off.shape[0] != k * k:
        raise StratifyError(f"offsets have {off.shape[0]} pixels, expected k*k = {k * k}")
    cells = np.arange(k * k)
    return ((off + np.stack([cells % k, cells // k], 1)[:, None, :]) / k).reshape(-1, 2)


def block_offsets(points, k: int, spp: int) -> np.ndarray:
    """Inverse of `block_points` (the pixel of each point is taken from its position in the array)."""
    cells = np.arange(k * k)
    q = np.asarray(points, dtype=np.float64).reshape(k * k, spp, 2) * k
    return q - np.stack([cells % k, cells // k], 1)[:, None, :]


def stratify_block(offsets, k: int, *, strata: int | None = None, iterations: int = DEFAULT_ITERATIONS,
                   temperature: float = DEFAULT_TEMPERATURE, alpha: float = 0.8, stuck_window: int = 3,
                   target_points=None, placement: str = "clamp", r_cut="bounded") -> tuple[np.ndarray, dict]:
    """Project a balanced block onto per-pixel ``m``-stratification and repair its RDF.

    ``strata``: ``None`` (N-rooks, ``m = spp``), a divisor ``m`` of spp, or ``"mj"``
    (multi-jittered, `project_multijitter`).

    ``offsets`` ``(k*k, spp, 2)`` is the balanced block; ``target_points`` (default: the block
    itself) gives the RDF to keep. The block is projected (`project_strata`), then ``iterations``
    steps of the RDF-matching descent (Eq. 8-9, `bnsampler.synthesis.synthesize`, starting at
    ``temperature``) pull its smoothed RDF back to the target's, with every step followed by the
    in-pixel clamp and the projection (the ``constrain`` hook), so each iterate, and the result,
    is exactly stratified with exactly ``spp`` samples per pixel. ``iterations=0`` is the
    projection alone. Deterministic (no random numbers are drawn after the projection).
    ``r_cut`` (d_hex; None: all pairs; ``"bounded"``: `bounded_cost_r_cut`) is the range of the
    RDF and the forces.

    Returns ``(offsets, info)``; ``info`` has ``strata``, ``energy_projected`` (E = ||g - g_t||
    after the projection), ``energy_after`` and ``defect_before``.

    >>> rng = np.random.default_rng(0)
    >>> off = rng.random((4, 16, 2))
    >>> new, info = stratify_block(off, 2, iterations=5)
    >>> new.shape, stratification_defect(new), info["defect_before"] > 0
    ((4, 16, 2), 0.0, True)
    """
    from .methods.common import bounded_cost_r_cut, rdf_target_of
    from .synthesis import synthesize

    off = _check_offsets(offsets)
    if not isinstance(k, (int, np.integer)) or k < 1 or off.shape[0] != k * k:
        raise StratifyError(f"k must be the block side (pixels = k*k = {off.shape[0]}), got {k!r}")
    spp = off.shape[1]
    mj = isinstance(strata, str) and strata == "mj"
    m = spp if mj else _check_strata(spp, strata)
    project = (lambda q: project_multijitter(q, placement=placement)) if mj else \
        (lambda q: project_strata(q, m, placement=placement))
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise StratifyError(f"iterations must be an integer >= 0, got {iterations!r}")
    if not (np.isfinite(temperature) and 0 < temperature <= 1):
        raise StratifyError(f"temperature must be in (0, 1], got {temperature!r}")
    n = k * k * spp
    src = block_points(off, k) if target_points is None else np.asarray(target_points, dtype=np.float64)
    if src.shape != (n, 2):
        raise StratifyError(f"target_points must have shape ({n}, 2), got {src.shape}")
    if isinstance(r_cut, str) and r_cut == "bounded":
        r_cut = bounded_cost_r_cut(n)
    g_t = rdf_target_of(src, r_cut)
    cells = np.arange(k * k)
    base = np.stack([cells % k, cells // k], 1)[:, None, :].astype(np.float64)

    def constrain(p: np.ndarray) -> np.ndarray:
        q = p.reshape(k * k, spp, 2) * k - base           # in-pixel offsets (may have left the pixel)
        q = project(np.clip(q, INSET, 1.0 - INSET))
        return ((q + base) / k).reshape(-1, 2)

    defect0 = stratification_defect(off, m)
    start = constrain(block_points(off, k))
    e_proj = float(np.sqrt(np.sum((rdf_target_of(start, r_cut) - g_t) ** 2)))
    pts, e_after = start, e_proj
    if iterations and spp > 1 and (m > 1 or mj):
        res = synthesize(g_t, n, init=start, r_cut=r_cut, t_start=temperature, alpha=alpha, stuck_window=stuck_window,
                         t_min=min(1e-3, temperature / 2), max_iterations=int(iterations), constrain=constrain)
        pts, e_after = res.points, float(res.energy)
    new = block_offsets(pts, k, spp)
    assert stratification_defect(new, m) == 0.0 and (not mj or (jitter_counts(new) == 1).all())
    return new, {"strata": "mj" if mj else m, "defect_before": defect0, "energy_projected": e_proj, "energy_after": e_after,
                 "iterations": int(iterations)}

