"""The one home of the synthesis set-up shared by every optimizer (Sec. 4 and `bnsampler.methods`).

Here, and nowhere else, are:

* `DEFAULTS` (the paper's Sec. 4 options of the Heck et al. loop) and `PROFILES` (``"paper"`` =
  `DEFAULTS`; ``"fast"``, the operating point of the shipped tiles, the patterns and the CLI);
* `synthesis_bins`: the RDF grid, ``n_bins = max(n, 64)`` bins over [0, 0.5] (the paper's n bins,
  at least 64 for tiny n) and the Gaussian smoothing ``min(8, n_bins / 16)`` bins (the paper's
  sigma = 8 / n_bins, scaled down for tiny n), and the cut-off grid `cutoff_bins`;
* `target_rdf` (g_t from a Spectrum, a callable or a table), `rdf_target_of` (a point set's own
  smoothed RDF as a target: the sampler's repair and stratification), `start_points`,
  `separate_coincident`, `prepare` (all of that for one run), `Clock` (the CPU-time budget);
* `SynthesisResult` and `Progress`, the results every method returns and reports.

Every method means the same by ``target``, ``n`` and ``seed``: the target is a
`bnsampler.spectra.Spectrum` (anything with ``rdf(r, n)``), a callable ``g_t(r)`` or an array of
g_t on the bin centres; the start set is ``default_rng(seed).random((n, 2))`` unless ``init`` is
given, so all methods start from the *same* random set for the same seed. This module imports no
optimizer and not `bnsampler.synthesis` (which dispatches to the optimizers), so there is no cycle.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .. import units
from ..errors import BNSamplerError
from ..pointset import validate_points, wrap
from ..rdf import bin_centers
from ..units import d_hex
from ..validation import is_int, is_real

__all__ = ["SynthesisError", "MethodError", "SynthesisResult", "Progress", "DEFAULTS", "PROFILES",
           "DEFAULT_R_CUT", "ALL_PAIRS_UP_TO", "FAR_FROM", "FAR_R_CUT", "FAR_FIELDS", "FINISHES", "FAR_K_FULL", "FAR_K_BOUNDED", "AUTO_IN_WORDS", "resolve_far_field", "resolve_far_k", "NEUTRAL_R_CUT", "NEUTRAL_FROM", "NEUTRAL_UP_TO", "AUTO_R_CUT", "resolve_r_cut", "bounded_cost_r_cut", "synthesis_bins", "cutoff_bins", "cutoff_taper", "taper", "target_rdf", "rdf_target_of",
           "start_points", "separate_coincident", "prepare", "check_options", "check_n", "Clock",
           "describe_target", "d_hex", "is_int", "is_real", "common_checks"]


class SynthesisError(BNSamplerError):
    """Invalid synthesis parameter; the message names it and its valid range."""


class MethodError(SynthesisError):
    """Invalid parameter of one optimizer; the message names it and its valid range."""


@dataclass(frozen=True)
class Progress:
    iteration: int
    temperature: float
    energy: float
    best_energy: float


@dataclass
class SynthesisResult:
    points: np.ndarray
    energy: float                 # E of the returned (best) point set
    iterations: int
    seconds: float
    history: np.ndarray           # (iterations, 3): temperature, E, F_max per iteration
    params: dict[str, Any] = field(default_factory=dict)
    target: dict[str, Any] = field(default_factory=dict)

    def metadata(self) -> dict[str, Any]:
        return {"target": self.target, "synthesis": self.params, "final_energy": self.energy,
                "iterations": self.iterations, "seconds": round(self.seconds, 3)}


# The paper's defaults (Sec. 4); every one is a keyword of `bnsampler.synthesis.synthesize`.
DEFAULTS: dict[str, Any] = dict(
    n_bins=None,          # None: max(n, 64) bins over r in [0, 0.5] (`synthesis_bins`)
    smoothing=None,       # None: 8 bins (sigma = 8/n_bins), at most n_bins/16 (`synthesis_bins`)
    alpha=0.9,            # temperature factor when stuck
    stuck_window=20,      # iterations without a new minimum of E before T is lowered
    t_start=1.0,
    t_min=1e-3,
    max_iterations=None,  # None: no cap (the schedule ends the run)
    time_budget=None,     # None: no cap; else stop after this many CPU seconds (eval compare)
    r_cut=None,           # None: all pairs on [0, 0.5] (the paper); x: forces and E on [0, x d_hex]; "auto": `resolve_r_cut`
    dtype="float64",
    exact_forces=False,
    start="random",       # start set when no init is given: "random" (the paper) or "jittered"
    far_field="auto",     # "auto": `resolve_far_field`; "nufft": the spectrum term of `farfield`; None: none
    far_k="auto",         # far field: modes 0 < |k| <= far_k nu_hex; "auto": `resolve_far_k`
    far_weight=1.0,       # far field: its force's rms relative to the near force's
    far_refresh=0.05,     # far field: recomputed once the points may have moved far_refresh / k_max
    far_dtype="float32",  # far field: precision of its transforms ("float32" or "float64", `farfield.FarField`)
    finish=None,          # None; "pairs" or "far": below T = finish_from the run goes on by that route (`FINISHES`)
    finish_from=0.01,     # finish: the temperature at which the finishing route takes over
)

# The cut-off of the fast profile ("auto"), in units of d_hex, chosen from the accuracy/time
# tables (eval/results/synthesis/synthesis_cutoff.md, cutoff_neutral.md): from NEUTRAL_FROM to
# NEUTRAL_UP_TO points NEUTRAL_R_CUT keeps the all-pairs quality (nu_eff, Omega within their seed
# spread) at a fraction of the time; at 16384 points no cut-off up to 12 d_hex does, so all pairs
# are kept up to ALL_PAIRS_UP_TO (and below NEUTRAL_FROM, where they are cheap); beyond, where
# all pairs are out of reach, DEFAULT_R_CUT is the knee. ALL_PAIRS_UP_TO is 18432 = 2 * 96^2, the
# largest tile the sampler's 16384-point default makes at a power-of-two sample count (spp * k^2
# with k the closest whole number), so that every such tile and table is built with all pairs.
NEUTRAL_R_CUT = 12.0
NEUTRAL_FROM, NEUTRAL_UP_TO = 2048, 4096
DEFAULT_R_CUT = 6.0
ALL_PAIRS_UP_TO = 18432
# With the far field in frequency space (`farfield`, far_field "auto"): above FAR_FROM points a
# target with a spectrum takes the cell list at FAR_R_CUT d_hex plus the far field, chosen from
# eval/results/synthesis/farfield_route.md; targets without one (a table of g_t) keep the route above.
# FAR_FROM is ALL_PAIRS_UP_TO: up to there all pairs reach a lower Omega than the far field at any
# far_k (the "all pairs" and "far_k 12" rows of farfield_route.md, over seeds in its second table),
# and every shipped table and tile study is made with all pairs.
FAR_FROM = ALL_PAIRS_UP_TO
FAR_R_CUT = 6.0
# far_k "auto": up to ALL_PAIRS_UP_TO points (where the far field runs only when asked for) the
# modes out to FAR_K_FULL nu_hex, beyond Omega's ring (nu0 + 10 nu_hex = 11.1 nu_hex for the densest
# step), which keeps the all-pairs Omega; beyond, FAR_K_BOUNDED nu_hex (nu0 plus about two nu_hex),
# whose cost fits a linear budget (eval/results/synthesis/farfield_route.md).
FAR_K_FULL = 12.0
FAR_K_BOUNDED = 3.0
AUTO_IN_WORDS = (f"below {NEUTRAL_FROM} points all pairs; {NEUTRAL_FROM}-{NEUTRAL_UP_TO} the cell list at "
              f"{NEUTRAL_R_CUT:g} d_hex; up to {ALL_PAIRS_UP_TO} all pairs; above {FAR_FROM} the cell list at "
              f"{FAR_R_CUT:g} d_hex plus the far field in frequency space (the ring-averaged power of the modes "
              f"up to {FAR_K_BOUNDED:g} nu_hex, matched to the target spectrum); a target without a spectrum "
              f"(a table of g_t): {DEFAULT_R_CUT:g} d_hex beyond {ALL_PAIRS_UP_TO}")  # "auto" in words, for help texts
AUTO_R_CUT = (f"{NEUTRAL_R_CUT:g} d_hex for {NEUTRAL_FROM}-{NEUTRAL_UP_TO} points; above {FAR_FROM}, "
              f"{FAR_R_CUT:g} d_hex plus the far field in frequency space for a target with a spectrum; "
              f"else {DEFAULT_R_CUT:g} d_hex beyond {ALL_PAIRS_UP_TO}; all pairs otherwise")  # "auto" in words
FAR_FIELDS = ("auto", "nufft", None)
# The finishing routes (``finish``): the cold end of the schedule (T below ``finish_from``) fixes
# the fine structure of the spectrum, which only a route that sees every pair distance (all
# pairs, or the far field out to FAR_K_FULL nu_hex) controls; the warm part runs on the cheaper
# route (eval/results/synthesis/finish.md).
FINISHES = {None: None, "pairs": {"r_cut": None, "far_field": None},
            "far": {"far_field": "nufft", "far_k": FAR_K_FULL}}

# "fast": the operating point the shipped tiles, the patterns and `bnsampler generate` use, chosen
# from the accuracy/time sweeps (eval/results/synthesis/synthesis_sweep.md, synthesis_cutoff.md):
# float32 forces, a stuck window of 5 and alpha = 0.8 reach the paper-defaults quality on the
# step target in a seventh of the iterations; r_cut "auto" (above).
PROFILES: dict[str, dict[str, Any]] = {
    "paper": dict(DEFAULTS),
    "fast": {**DEFAULTS, "dtype": "float32", "stuck_window": 5, "alpha": 0.8, "r_cut": "auto"},
}


def bounded_cost_r_cut(n: int) -> float | None:
    """The cut-off only where all pairs are out of reach: None up to `ALL_PAIRS_UP_TO` points,
    `DEFAULT_R_CUT` beyond. What the sampler's RDF repair and stratification use (the shipped
    tables were built with it; the neutral cut-off of "auto" was measured for synthesis only).

    >>> bounded_cost_r_cut(4096), bounded_cost_r_cut(65536)
    (None, 6.0)
    """
    return None if n <= ALL_PAIRS_UP_TO else DEFAULT_R_CUT


def resolve_r_cut(n: int, r_cut, far: bool = False) -> float | None:
    """``r_cut`` in d_hex for ``n`` points; ``"auto"``: `NEUTRAL_R_CUT` from `NEUTRAL_FROM` to
    `NEUTRAL_UP_TO` points; above `FAR_FROM`, `FAR_R_CUT` where the far field can run (``far``),
    else `bounded_cost_r_cut`. None and numbers are returned as they are.

    >>> [resolve_r_cut(n, "auto") for n in (1024, 2048, 4096, 16384, 65536)], resolve_r_cut(4096, 3.0)
    ([None, 12.0, 12.0, None, 6.0], 3.0)
    >>> [resolve_r_cut(n, "auto", far=True) for n in (4096, 16384, 65536)]
    [12.0, None, 6.0]
    """
    if isinstance(r_cut, str) and r_cut == "auto":
        if NEUTRAL_FROM <= n <= NEUTRAL_UP_TO:
            return NEUTRAL_R_CUT
        return FAR_R_CUT if far and n > FAR_FROM else bounded_cost_r_cut(n)
    return r_cut


def resolve_far_k(n: int, far_k):
    """``far_k`` in units of nu_hex; ``"auto"``: `FAR_K_FULL` up to `ALL_PAIRS_UP_TO` points, else
    `FAR_K_BOUNDED`. Numbers are returned as they are.

    >>> resolve_far_k(16384, "auto"), resolve_far_k(65536, "auto"), resolve_far_k(65536, 5.0)
    (12.0, 3.0, 5.0)
    """
    if isinstance(far_k, str) and far_k == "auto":
        return FAR_K_FULL if n <= ALL_PAIRS_UP_TO else FAR_K_BOUNDED
    return far_k


def resolve_far_field(n: int, far_field, r_cut: float | None, has_spectrum: bool) -> str | None:
    """The far-field route: ``"nufft"`` or None. ``"auto"`` takes it above `FAR_FROM` points
    where the cell list cuts (``r_cut`` below the torus half-width) and the target has a spectrum.

    >>> resolve_far_field(65536, "auto", 6.0, True), resolve_far_field(4096, "auto", 12.0, True)
    ('nufft', None)
    """
    if far_field not in FAR_FIELDS:
        raise SynthesisError(f"far_field must be one of {list(FAR_FIELDS)}, got {far_field!r}")
    cuts = r_cut is not None and not isinstance(r_cut, str) and r_cut * d_hex(n) < 0.5
    if far_field == "nufft":
        if not has_spectrum:
            raise SynthesisError("far_field='nufft' needs a target with a spectrum (bnsampler.spectra), "
                                 "not a g_t given as a callable or a table")
        if not cuts:
            raise SynthesisError("far_field='nufft' needs a cut-off r_cut below the torus half-width "
                                 f"(0.5 / d_hex = {0.5 / d_hex(n):.4g} for n={n}), got {r_cut!r}")
        return "nufft"
    if far_field == "auto" and has_spectrum and cuts and n > FAR_FROM:
        return "nufft"
    return None


def synthesis_bins(n: int, n_bins: int | None = None, smoothing: float | None = None) -> tuple[int, float]:
    """The RDF grid of a synthesis of ``n`` points: ``(n_bins over [0, 0.5], smoothing in bins)``.

    ``None`` means the default: ``max(n, 64)`` bins (the paper's n, at least 64) and
    ``min(8, n_bins / 16)`` bins of Gaussian smoothing (the paper's sigma = 8 / n_bins).

    >>> synthesis_bins(4096), synthesis_bins(100)
    ((4096, 8.0), (100, 6.25))
    """
    nb = max(int(n), 64) if n_bins is None else n_bins
    sm = min(8.0, nb / 16) if smoothing is None else smoothing
    return nb, sm


def cutoff_bins(n: int, n_bins: int, r_cut: float | None) -> tuple[int, float]:
    """Bins below the cut-off: ``(count, r_max)``, the first ``count`` of ``n_bins`` bins over [0, 0.5].

    ``r_cut`` is in units of d_hex; None, or a cut-off at or beyond the torus half-width 0.5,
    keeps every bin (all pairs). The grid's bin width stays 0.5 / n_bins whatever the cut-off.

    >>> cutoff_bins(4096, 4096, None), cutoff_bins(4096, 4096, 4.0)
    ((4096, 0.5), (551, 0.0672607421875))
    """
    if r_cut is None or r_cut * d_hex(n) >= 0.5:
        return n_bins, 0.5
    dr = 0.5 / n_bins
    k = min(n_bins, max(1, math.ceil(r_cut * d_hex(n) / dr - 1e-9)))
    return k, k * dr


def taper(r, r_max: float, width: float) -> np.ndarray:
    """``sin^2`` ramp at the distances ``r``: 1 up to ``r_max - width``, 0 from ``r_max`` on.

    >>> [round(float(x), 3) for x in taper(np.array([0.0, 0.75, 1.0, 2.0]), 1.0, 0.5)]
    [1.0, 0.5, 0.0, 0.0]
    """
    x = np.clip((r_max - np.asarray(r, dtype=np.float64)) / width, 0.0, 1.0)
    return np.sin(0.5 * np.pi * x) ** 2


def cutoff_taper(n: int, n_bins: int, r_max: float) -> np.ndarray:
    """Weights that fade the force table to 0 over the last d_hex below the cut-off ``r_max``.

    `taper` from 1 at ``r_max - d_hex`` to 0 at ``r_max``, on the centres of ``n_bins`` bins over
    [0, r_max]: the force of Eq. (8) then ends continuously at the cut-off.

    >>> w = cutoff_taper(4096, 551, 0.06726)
    >>> float(w[0]), bool(w[-1] < 0.01), bool(np.all(np.diff(w) <= 0))
    (1.0, True, True)
    """
    return taper(bin_centers(n_bins, r_max), r_max, d_hex(n))


def check_n(n: Any, error: type[Exception] = MethodError) -> int:
    return units.check_n(n, max_n=units.MAX_N, error=error)


def check_options(options: dict, defaults: dict, checks: Callable[[dict], list], method: str) -> dict:
    """Merge ``options`` into ``defaults`` and validate; ``checks(p)`` -> [(name, ok, valid range)]."""
    unknown = set(options) - set(defaults)
    if unknown:
        raise MethodError(f"unknown {method} option(s) {sorted(unknown)}; valid: {sorted(defaults)}")
    p = dict(defaults)
    p.update(options)
    for name, ok, valid in checks(p):
        if not ok:
            raise MethodError(f"{method}: {name} must be {valid}, got {p[name]!r}")
    return p


def common_checks(p: dict) -> list:
    return [
        ("n_bins", p["n_bins"] is None or is_int(p["n_bins"], 8, 1 << 22), "None or an integer in [8, 4194304]"),
        ("r_max", is_real(p.get("r_max", 0.5), 0.0, 0.5, lo_open=True), "in (0, 0.5]"),
        ("max_iterations", p["max_iterations"] is None or is_int(p["max_iterations"], 1), "None or an integer >= 1"),
        ("time_budget", p["time_budget"] is None or is_real(p["time_budget"], 0.0, 1e7, lo_open=True),
         "None or seconds > 0"),
    ]


def target_rdf(target, n: int, r: np.ndarray) -> np.ndarray:
    """g_t at the bin centres ``r`` from a Spectrum, a callable g_t(r) or an array (checked finite).

    An array is g_t on the bin centres; one longer than ``r`` (a table over [0, 0.5] used with a
    cut-off) is cut to ``len(r)``.
    """
    if isinstance(target, np.ndarray):  # g_t already tabulated on the bin centres
        g = target[:len(r)] if target.ndim == 1 and len(target) > len(r) else target
    else:
        g = target.rdf(r, n) if hasattr(target, "rdf") else target(r)
    g = np.asarray(g, dtype=np.float64)
    if g.shape != r.shape or not np.all(np.isfinite(g)):
        raise SynthesisError("target RDF must be finite at every bin centre")
    return g


def rdf_target_of(points: np.ndarray, r_cut=None) -> np.ndarray:
    """A point set's own smoothed RDF on the synthesis grid of its n: a tabulated target g_t.

    What the sampler's RDF repair and the stratification pull a modified tile back to. ``r_cut``
    as in `bnsampler.synthesis.synthesize`: with a cut-off only the bins below it, from the pairs
    the descent itself sees (the cell list: linear cost in n), smoothed as the descent smooths.

    >>> p = np.random.default_rng(0).random((256, 2))
    >>> rdf_target_of(p).shape, rdf_target_of(p, 4.0).shape
    ((256,), (138,))
    """
    from ..kernels import pair_histogram
    from ..rdf import gaussian_smooth, rdf_from_histogram
    pts = validate_points(points)
    n = len(pts)
    n_bins, smoothing = synthesis_bins(n)
    nb, r_max = cutoff_bins(n, n_bins, resolve_r_cut(n, r_cut))
    return gaussian_smooth(rdf_from_histogram(pair_histogram(pts, nb, r_max), n, r_max), smoothing)


START = ("random", "jittered")


def start_points(n: int, rng: np.random.Generator, start: str = "random") -> np.ndarray:
    """The start set: uniform random (the paper), or jittered (one point in each of n random
    cells of a ceil(sqrt(n))^2 grid, uniform within its cell).

    >>> p = start_points(10, np.random.default_rng(0), "jittered")
    >>> p.shape, bool(((p >= 0) & (p < 1)).all())
    ((10, 2), True)
    """
    if start == "random":
        return rng.random((n, 2))
    if start == "jittered":
        k = math.isqrt(n - 1) + 1
        cells = np.sort(rng.choice(k * k, size=n, replace=False)) if k * k > n else np.arange(n)
        ij = np.stack((cells % k, cells // k), axis=1)
        return wrap((ij + rng.random((n, 2))) / k)
    raise SynthesisError(f"start must be one of {list(START)}, got {start!r}")


def separate_coincident(points: np.ndarray, rng: np.random.Generator, scale: float) -> np.ndarray:
    """Jitter exact duplicates: coincident points feel no force (no direction), so they would stay stuck."""
    _, first = np.unique(points, axis=0, return_index=True)
    dup = np.ones(len(points), dtype=bool)
    dup[first] = False
    if dup.any():
        points = points.copy()
        points[dup] += rng.normal(scale=scale, size=(int(dup.sum()), 2))
        points = wrap(points)
    return points


def prepare(target, n: int, *, seed, init, allow_unrealizable: bool, n_bins: int, r_max: float,
            start: str = "random"):
    """Validate, check realizability, build the bin grid, the target g_t and the start set.

    ``n_bins`` bins of width ``r_max / n_bins`` over [0, r_max]. Returns ``(n, rng, r, g_t, points)``.
    """
    n = check_n(n)
    if hasattr(target, "power") and not allow_unrealizable:
        from ..spectra import require_realizable
        require_realizable(target, n)
    rng = np.random.default_rng(seed)
    r = bin_centers(n_bins, r_max)
    g_t = target_rdf(target, n, r)
    pts = start_points(n, rng, start) if init is None else validate_points(init, name="init").copy()
    if len(pts) != n:
        raise MethodError(f"init has {len(pts)} points, expected n={n}")
    pts = separate_coincident(pts, rng, 1e-3 / math.sqrt(n))
    return n, rng, r, g_t, pts


def describe_target(target) -> dict:
    if isinstance(target, np.ndarray):
        return {"kind": "tabulated g_t"}
    return target.describe() if hasattr(target, "describe") else {"kind": "callable"}


class Clock:
    """Clock of one run with an optional budget in CPU seconds of this process.

    The budget counts CPU time (all threads), not wall time: on a machine shared with other jobs
    wall time depends on their load, CPU time much less, so equal budgets mean equal compute.
    ``elapsed`` is the wall time, ``cpu`` the CPU time since the start.
    """

    def __init__(self, budget: float | None):
        self.t0 = time.perf_counter()
        self.c0 = time.process_time()
        self.budget = None if budget is None else float(budget)

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    @property
    def cpu(self) -> float:
        return time.process_time() - self.c0

    def out(self) -> bool:
        return self.budget is not None and self.cpu >= self.budget
