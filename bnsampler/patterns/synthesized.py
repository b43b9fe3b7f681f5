"""Step and single-peak blue noise: spectrum-matched point sets (paper Sec. 3, synthesized by Sec. 4).

Both are `bnsampler.synthesis.synthesize` runs against a target from `bnsampler.spectra`; every
synthesis option (``alpha``, ``stuck_window``, ``n_bins``, ``smoothing``, ...) is a pattern
parameter too, with the defaults of the ``fast`` profile (`bnsampler.synthesis.PROFILES`).
"""
from __future__ import annotations

from .. import spectra
from ..methods.common import AUTO_R_CUT, PROFILES, SynthesisResult
from . import Pattern, register

# The profiles ("fast": the shipped tiles' and the CLI's; "paper": Sec. 4 verbatim) and every
# default live in `bnsampler.methods.common` (re-exported by `bnsampler.synthesis`).
PROFILE: dict = PROFILES["fast"]
PAPER_PROFILE: dict = PROFILES["paper"]

_SYNTH_PARAMS = {
    "n_bins": (None, "RDF/force bins over r in [0, 0.5] (None: max(n, 64))"),
    "smoothing": (None, "Gaussian RDF smoothing, sigma in bins (None: min(8, n_bins/16))"),
    "alpha": (PROFILE["alpha"], "temperature factor when stuck"),
    "stuck_window": (PROFILE["stuck_window"], "iterations without a new best E before T *= alpha"),
    "t_min": (PROFILE["t_min"], "stop when T falls below this"),
    "max_iterations": (PROFILE["max_iterations"], "iteration cap (None: none)"),
    "dtype": (PROFILE["dtype"], "float32 or float64 force arithmetic"),
    "r_cut": (PROFILE["r_cut"], f"forces and RDF on [0, r_cut d_hex] (None: all pairs; auto: {AUTO_R_CUT})"),
    "start": (PROFILE["start"], "start set: random or jittered"),
    "exact_forces": (PROFILE["exact_forces"], "recompute the histogram before the forces (2x cost)"),
    "finish": (PROFILE["finish"], "below finish_from go on by all pairs (pairs) or the far field to 12 nu_hex (far)"),
    "finish_from": (PROFILE["finish_from"], "temperature at which finish takes over"),
}
_SYNTH_KEYS = tuple(_SYNTH_PARAMS)


def _split(params: dict) -> tuple[dict, dict]:
    opts = {k: params.pop(k) for k in list(params) if k in _SYNTH_KEYS}
    return params, opts


def _run(spectrum_name: str, n: int, seed: int, callback=None, allow_unrealizable=False,
         profile: str = "fast", **params) -> SynthesisResult:
    spec_params, opts = _split({k: v for k, v in params.items() if v is not None or k in _SYNTH_KEYS})
    from ..synthesis import synthesize  # numba is imported when a set is synthesized, not at registration
    target = spectra.get_spectrum(spectrum_name, **spec_params)
    return synthesize(target, n, seed=seed, callback=callback, allow_unrealizable=allow_unrealizable,
                      profile=profile, **opts)


def run_step(n: int, *, seed: int = 0, **params) -> SynthesisResult:
    return _run("step", n, seed, **params)


# Fig. 5(e) as the paper states it (nu0 = 1.66 nu_max, bnsampler.spectra.PAPER_SINGLE_PEAK) fails
# Eq. (5) (min g_t = -0.20): no member of the family is realizable at 1.66 nu_max (docs/spectra-presets.md).
# The paper synthesizes it anyway, and so does this pattern: the optimizer then realizes an RDF
# with g >= 0 (a hard core where g_t < 0), and the measured sets land on Table I's row (docs/paper.md).
# Preset "e" is the best *realizable* member (nu0 = 1.516 nu_max; measured: eval/results/fig5/fig5.md).
DEFAULT_PEAK_PRESET = "e-paper"
_KNOWN_UNREALIZABLE = {"e-paper"}


def run_single_peak(n: int, *, seed: int = 0, preset: str = DEFAULT_PEAK_PRESET, **params) -> SynthesisResult:
    if preset in _KNOWN_UNREALIZABLE:
        params.setdefault("allow_unrealizable", True)
    return _run(preset, n, seed, **params)


def run_tabulated(n: int, *, seed: int = 0, spectrum: str | None = None, **params) -> SynthesisResult:
    if spectrum is None:
        raise spectra.SpectrumError("pattern 'tabulated' needs spectrum=FILE (a file of 'nu P' lines)")
    return _run("tabulated", n, seed, path=spectrum, **params)


def step(n: int, *, seed: int = 0, **params):
    """Step blue noise (Sec. 3.1): ``P = H(nu - nu0)``, ``nu0`` in units of ``nu_max``."""
    return run_step(n, seed=seed, **params).points


def single_peak(n: int, *, seed: int = 0, **params):
    """Single-peak blue noise (Sec. 3.3); no parameters means Fig. 5(e)."""
    return run_single_peak(n, seed=seed, **params).points


def tabulated(n: int, *, seed: int = 0, **params):
    """A point set matching a tabulated spectrum read from the file ``spectrum``."""
    return run_tabulated(n, seed=seed, **params).points


_CB = {"profile": ("fast", "synthesis defaults: 'fast' (float32, window 5, alpha 0.8, r_cut) or 'paper' (Sec. 4)"),
       "callback": (None, "progress callback(Progress) per iteration (API only)"),
       "allow_unrealizable": (False, "synthesize even if the target fails Eq. (5)")}

register(Pattern("step", step, "step blue noise: spectrum a step at nu0 (Heck et al. 2013, Sec. 3.1)",
                 citation="Heck, Schlömer & Deussen 2013", note="F", synthesized=True, run=run_step,
                 group="Low aliasing", slow=True,
                 params={"nu0": (1.0, "step frequency in units of nu_max = sqrt(n/pi)"),
                         **_SYNTH_PARAMS, **_CB}))
register(Pattern("single-peak", single_peak,
                 "single-peak blue noise: a smoothed step with one peak (Heck et al. 2013, Sec. 3.3, Fig. 5e)",
                 citation="Heck, Schlömer & Deussen 2013", note="", synthesized=True, run=run_single_peak,
                 group="Eff. Nyquist", slow=True,
                 params={"preset": (DEFAULT_PEAK_PRESET, "Fig. 5 configuration: a..e, or e-paper (the paper's 5e at 1.66 nu_max)"),
                         "nu0": (None, "peak frequency in units of nu_max (None: preset's)"),
                         "p0": (None, "peak mass at 4096 points (None: preset's)"),
                         "sigma": (None, "Gaussian width at 4096 points (None: preset's)"),
                         **_SYNTH_PARAMS, **_CB}))
register(Pattern("tabulated", tabulated, "matches a user spectrum from a file of 'nu P' lines",
                 citation="Heck, Schlömer & Deussen 2013, Sec. 4", synthesized=True, run=run_tabulated,
                 needs_input=True, slow=True, test_params={"spectrum": str(spectra.EXAMPLE_FILE)},
                 params={"spectrum": (None, "path of the tabulated spectrum"), **_SYNTH_PARAMS, **_CB}))
