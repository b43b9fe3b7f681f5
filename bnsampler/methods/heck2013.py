"""Heck, Schlömer & Deussen 2013, Sec. 4: RDF matching by geometric forces (the paper's own method).

The target spectrum P_t is turned into a target RDF g_t by the Hankel transform (Eq. 15). From a
random start, every point is pushed by the forces of Eq. (8),

    F_i = sum_{j != i} f(r_ij) (x_i - x_j) / r_ij^2,    f(r) = G(r) - G_t(r)   (Eq. 9),

with G, G_t the running integrals of the current (smoothed) RDF and of the target. Each step
moves the points by ``x += (T / sqrt(n)) F / F_max``: the largest move is T/sqrt(n), about T
point spacings. (The paper prints h = T F_max / sqrt(n); a step *proportional* to F_max would
make the move scale with F_max^2, and the authors' own code limits each move to T/sqrt(n), so
we read it as a bound on the move.) The temperature T starts at 1 and is multiplied by alpha
whenever the energy E = ||g - g_t||_2 has not reached a new minimum for ``stuck_window``
iterations; the run stops when T < t_min. The point set with the lowest E is returned.

Cost: one fused pass over the pairs per iteration computes the forces *and* the histogram of the
current positions (`bnsampler.kernels.forces_and_histogram`). The force of iteration k therefore
uses f from the histogram of iteration k-1's positions; points move at most T/sqrt(n) per step,
so f changes little, and ``exact_forces=True`` (a separate histogram pass first, twice the cost)
measures the effect (eval/bench/bench_synthesis.py).

Cut-off (``r_cut``, units of d_hex): the paper uses every pair on [0, 0.5]. With ``r_cut`` the
forces, the histogram and E are all taken on [0, r_cut d_hex] only (the first bins of the same
grid), and the kernel's cell list visits only neighbouring pairs: the cost per iteration is then
linear in n. f is faded to 0 over the last d_hex below the cut-off (`common.cutoff_taper`): a
force that stops abruptly at r_cut piles pairs up just beyond it (measured: most of the RDF
error of a hard cut sits in [r_cut, r_cut + 1] d_hex). ``r_cut`` at or beyond the torus
half-width means all pairs. The accuracy it costs: eval/results/synthesis/synthesis_cutoff.md.

Far field (``far_field``, `bnsampler.methods.farfield`): beside a cut-off, the ring-averaged
power of the modes ``0 < |k| <= far_k nu_hex`` is matched to the target's P_t (Eq. 3/15: the
RDF beyond the cut-off is the fine structure of the spectrum). Its exact gradient ``G`` is added
to the near force as ``F - far_weight (|F| / |G|) G`` (norms over all points), so the largest
move stays T/sqrt(n). It is recomputed once the points may have moved ``far_refresh / k_max``
since the last evaluation (the sum of the step bounds T/sqrt(n)), and the state's score is the
geometric mean of E and the far field's rms ring deviation. ``"auto"`` takes it above
`common.FAR_FROM` points for targets with a spectrum (`common.resolve_far_field`). Its
transforms run in ``far_dtype`` (float32 by default: eval/results/synthesis/farfield_nufft.md
for the time and error, farfield_route.md for what it does to the sets).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .. import kernels
from ..pointset import wrap
from ..rdf import gaussian_smooth, rdf_from_histogram
from . import common, farfield
from .common import DEFAULTS, PROFILES, SynthesisError, SynthesisResult, Progress

__all__ = ["heck2013"]


def _checks(p: dict) -> list:
    ir, rr = common.is_int, common.is_real
    return [
        ("n_bins", ir(p["n_bins"], 8, 1 << 22), "an integer in [8, 4194304]"),
        ("smoothing", rr(p["smoothing"], 0.0, p["n_bins"] / 4), "in [0, n_bins/4] bins"),
        ("alpha", rr(p["alpha"], 0.0, 1.0, lo_open=True, hi_open=True), "in (0, 1)"),
        ("stuck_window", ir(p["stuck_window"], 1), "an integer >= 1"),
        ("t_start", rr(p["t_start"], 0.0, 10.0, lo_open=True), "in (0, 10]"),
        ("t_min", rr(p["t_min"], 0.0, p["t_start"], lo_open=True, hi_open=True), "in (0, t_start)"),
        ("max_iterations", p["max_iterations"] is None or ir(p["max_iterations"], 1), "None or an integer >= 1"),
        ("time_budget", p["time_budget"] is None or rr(p["time_budget"], 0.0, 1e9, lo_open=True), "None or > 0 seconds"),
        ("r_cut", p["r_cut"] is None or rr(p["r_cut"], 0.0, 1e6, lo_open=True), "None (all pairs), 'auto' or > 0 (units of d_hex)"),
        ("dtype", p["dtype"] in ("float32", "float64"), "'float32' or 'float64'"),
        ("start", p["start"] in common.START, f"one of {list(common.START)}"),
        ("far_k", rr(p["far_k"], 0.0, 16.0, lo_open=True), "'auto' or in (0, 16] (units of nu_hex)"),
        ("far_weight", rr(p["far_weight"], 0.0, 100.0, lo_open=True), "in (0, 100]"),
        ("far_refresh", rr(p["far_refresh"], 0.0, 10.0), "in [0, 10] (0: every iteration)"),
        ("far_dtype", p["far_dtype"] in farfield.DTYPES, f"one of {list(farfield.DTYPES)}"),
        ("finish", p["finish"] in common.FINISHES, f"one of {list(common.FINISHES)}"),
        ("finish_from", p["finish"] is None or rr(p["finish_from"], p["t_min"], p["t_start"], lo_open=True,
                                                  hi_open=True), "in (t_min, t_start)"),
    ]


def options(n: int, options: dict, profile: str = "paper", has_spectrum: bool = False) -> dict:
    """The profile's options with ``options`` applied, defaults resolved for ``n``, and checked.

    ``has_spectrum``: the target has a power spectrum, so the far field can run (`common.resolve_far_field`).
    """
    if profile not in PROFILES:
        raise SynthesisError(f"profile must be one of {sorted(PROFILES)}, got {profile!r}")
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise SynthesisError(f"unknown synthesis option(s) {sorted(unknown)}; valid: {sorted(DEFAULTS)}")
    p = {**PROFILES[profile], **options}
    if not (p["n_bins"] is None or common.is_int(p["n_bins"], 8, 1 << 22)):
        raise SynthesisError(f"n_bins must be None or an integer in [8, 4194304], got {p['n_bins']!r}")
    p["n_bins"], p["smoothing"] = common.synthesis_bins(n, p["n_bins"], p["smoothing"])
    far_ok = has_spectrum and p["far_field"] in ("auto", "nufft")
    p["r_cut"] = common.resolve_r_cut(n, p["r_cut"], far=far_ok)
    p["far_k"] = common.resolve_far_k(n, p["far_k"])
    for name, ok, valid in _checks(p):
        if not ok:
            raise SynthesisError(f"{name} must be {valid}, got {p[name]!r}")
    p["n_bins"] = int(p["n_bins"])
    p["smoothing"] = float(p["smoothing"])
    p["exact_forces"] = bool(p["exact_forces"])
    p["far_field"] = common.resolve_far_field(n, p["far_field"], p["r_cut"], has_spectrum)
    return p


def _combine(F: np.ndarray, G: np.ndarray, weight: float) -> np.ndarray:
    """Near force ``F`` plus the far force ``-G`` scaled to ``weight`` times ``F``'s rms (in place)."""
    fr = math.sqrt(float(np.einsum("ij,ij->", F, F, dtype=np.float64)))
    gr = math.sqrt(float(np.einsum("ij,ij->", G, G)))
    if gr > 0 and fr > 0:
        F -= (weight * fr / gr) * G.astype(F.dtype, copy=False)
    elif gr > 0:
        F -= G.astype(F.dtype, copy=False)
    return F


def heck2013(target, n: int, *, seed: int = 0, init: np.ndarray | None = None,
             callback: Callable[[Progress], None] | None = None, allow_unrealizable: bool = False,
             constrain: Callable[[np.ndarray], np.ndarray] | None = None, profile: str = "paper",
             **opts) -> SynthesisResult:
    """Synthesize ``n`` points whose RDF matches ``target``'s by the forces of Eq. (8)-(9).

    Called through `bnsampler.synthesis.synthesize` (same arguments); options: `DEFAULTS`,
    starting from the ``profile`` (`PROFILES`). ``constrain(points)`` replaces the toroidal wrap
    after each move (the Mitsuba sampler keeps points inside their pixels with it).
    """
    n = common.check_n(n, SynthesisError)
    power = farfield.far_power_target(target)
    p = options(n, opts, profile, has_spectrum=power is not None)
    if p["finish"] is not None:
        if p["finish"] == "far":  # the far field goes beside the cut-off: refused up front if it cannot
            common.resolve_far_field(n, "nufft", p["r_cut"], power is not None)
        return _finished(target, n, p, opts, seed=seed, init=init, callback=callback,
                         allow_unrealizable=allow_unrealizable, constrain=constrain, profile=profile)
    nb_all, dtype = p["n_bins"], np.dtype(p["dtype"])
    n_bins, r_max = common.cutoff_bins(n, nb_all, p["r_cut"])
    n, rng, r, g_t, pts = common.prepare(target, n, seed=seed, init=init,
                                         allow_unrealizable=allow_unrealizable, n_bins=n_bins,
                                         r_max=r_max, start=p["start"])
    dr = r_max / n_bins
    G_t = (np.cumsum(g_t) - 0.5 * g_t) * dr  # integral from 0 to each bin centre

    w = common.cutoff_taper(n, n_bins, r_max) if n_bins < nb_all else 1.0

    def energy_and_f(hist):
        g = gaussian_smooth(rdf_from_histogram(hist, n, r_max), p["smoothing"])
        G = (np.cumsum(g) - 0.5 * g) * dr
        return float(np.sqrt(np.sum((g - g_t) ** 2))), (G - G_t) * w

    clock = common.Clock(p["time_budget"])
    far = _Far(n, power, p) if p["far_field"] else None
    step_scale = 1.0 / math.sqrt(n)
    E_near, f = energy_and_f(kernels.pair_histogram(pts, n_bins, r_max))
    E = far.score(E_near, pts, 0.0) if far else E_near
    best_E, best_pts = E, pts.copy()
    T, stuck, it = p["t_start"], 0, 0
    history = []
    while T >= p["t_min"] and (p["max_iterations"] is None or it < p["max_iterations"]) and not clock.out():
        F, hist = kernels.forces_and_histogram(pts, f, r_max, dtype=dtype)
        if it > 0:  # hist is of the current positions: it scores the previous move
            E_near, f = energy_and_f(hist)
            E = far.score(E_near, pts, T * step_scale) if far else E_near
            if E < best_E:
                best_E, best_pts, stuck = E, pts.copy(), 0
            else:
                stuck += 1
                if stuck >= p["stuck_window"]:
                    T *= p["alpha"]
                    stuck = 0
            if p["exact_forces"]:
                F, _ = kernels.forces_and_histogram(pts, f, r_max, dtype=dtype)
        if far is not None:
            F = _combine(F, far.gradient, p["far_weight"])
        fmax = float(np.sqrt(np.einsum("ij,ij->i", F, F).max()))
        history.append((T, E, fmax))
        if callback is not None:
            callback(Progress(it, T, E, best_E))
        if not np.isfinite(fmax):
            raise FloatingPointError(f"non-finite force at iteration {it}")
        if fmax > 0:
            F *= T * step_scale / fmax
            F += pts
            pts = wrap(F) if constrain is None else constrain(F)
        it += 1
    # The last move is scored too, so the returned set is the best one actually evaluated.
    E_near, _ = energy_and_f(kernels.pair_histogram(pts, n_bins, r_max))
    E = far.score(E_near, pts, math.inf) if far else E_near
    if E < best_E:
        best_E, best_pts = E, pts
    p_out = {k: (v if not isinstance(v, np.dtype) else str(v)) for k, v in p.items()}
    p_out.update(seed=int(seed), method="heck2013", profile=profile, r_max=r_max,
                 kernel=kernels.kernel_method(n, r_max),
                 route=("cells+far" if far else kernels.kernel_method(n, r_max)))
    if far is not None:
        p_out.update(far_evaluations=far.ff.evaluations, far_modes=int(far.ff.M))
    return SynthesisResult(points=best_pts, energy=best_E, iterations=it, seconds=clock.elapsed,
                           history=np.array(history, dtype=np.float64).reshape(-1, 3),
                           params=p_out, target=common.describe_target(target))


class _Far:
    """The far field of one run: refreshed once the points may have moved ``far_refresh / k_max``.

    The score of a state is the geometric mean of the near energy and the far field's rms ring
    deviation ``sqrt(E_far)``, so a relative gain in either counts the same.
    """

    def __init__(self, n: int, power, p: dict):
        self.ff = farfield.FarField(n, power, p["far_k"], dtype=p["far_dtype"])
        self.limit = p["far_refresh"] / self.ff.k_abs
        self.moved = math.inf
        self.E_far = math.nan
        self.gradient = None

    def score(self, E_near: float, pts: np.ndarray, moved: float) -> float:
        """``moved``: the bound on any point's move since the last call (T / sqrt(n))."""
        self.moved += moved
        if self.moved >= self.limit or self.gradient is None:
            self.E_far, self.gradient = self.ff.energy_and_gradient(pts)
            self.moved = 0.0
        return math.sqrt(E_near * math.sqrt(self.E_far))


def _finished(target, n: int, p: dict, opts: dict, *, seed, init, callback, allow_unrealizable, constrain,
              profile) -> SynthesisResult:
    """The run with a finishing route: down to ``finish_from`` by the options' route, then from
    there to ``t_min`` by `common.FINISHES` [finish], from the first stage's best set.

    A time budget and an iteration cap bound both stages together; the result is the second
    stage's (its E, by the finishing route's definition), with both stages' histories.
    """
    kw = dict(seed=seed, callback=callback, allow_unrealizable=allow_unrealizable, constrain=constrain,
              profile=profile)
    first = heck2013(target, n, init=init, **{**opts, "finish": None, "t_min": p["finish_from"]}, **kw)
    rest = {}
    if p["max_iterations"] is not None:
        rest["max_iterations"] = p["max_iterations"] - first.iterations
    if p["time_budget"] is not None:
        rest["time_budget"] = p["time_budget"] - first.seconds
    if min(rest.values(), default=1) <= 0:  # the budget ended in the first stage
        first.params.update(finish=p["finish"], finish_from=p["finish_from"], stages=[_stage(first)])
        return first
    if callback is not None:
        kw["callback"] = lambda pr: callback(Progress(pr.iteration + first.iterations, pr.temperature,
                                                      pr.energy, pr.best_energy))
    route = common.FINISHES[p["finish"]]
    second = heck2013(target, n, init=first.points,
                      **{**opts, "finish": None, "t_start": p["finish_from"], **route, **rest}, **kw)
    params = dict(second.params)
    params.update(finish=p["finish"], finish_from=p["finish_from"], t_start=p["t_start"],
                  route=f"{first.params['route']}, then {second.params['route']}",
                  stages=[_stage(first), _stage(second)])
    return SynthesisResult(points=second.points, energy=second.energy, iterations=first.iterations + second.iterations,
                           seconds=first.seconds + second.seconds,
                           history=np.concatenate([first.history, second.history]), params=params,
                           target=second.target)


def _stage(res: SynthesisResult) -> dict:
    """One stage of a finished run, as its ``params["stages"]`` lists it."""
    return ({k: res.params.get(k) for k in ("route", "r_cut", "far_k", "far_evaluations")}
            | {"iterations": res.iterations, "seconds": round(res.seconds, 3)})
