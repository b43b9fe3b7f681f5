"""Synthesis of point sets with a target power spectrum (paper Sec. 4): the one entry point.

`synthesize` dispatches to the optimizers of `bnsampler.methods` (``method="heck2013"``, the
paper's RDF matching by geometric forces, is the default; ``"zhou2012"``, ``"oztireli2012"``,
``"annealing"`` are the alternatives of `eval compare`). The defaults and the set-up they share
(bins, smoothing, profiles, target RDF, start set, results) live in `bnsampler.methods.common`
and are re-exported here: `DEFAULTS` (the paper's Sec. 4 options), `PROFILES` (``"paper"``,
``"fast"``), `synthesis_bins`, `SynthesisResult`, `Progress`, `SynthesisError`.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from . import methods
from .methods.common import (DEFAULT_R_CUT, DEFAULTS, PROFILES, Progress, SynthesisError,
                             SynthesisResult, rdf_target_of, synthesis_bins, target_rdf)

__all__ = ["synthesize", "SynthesisResult", "Progress", "SynthesisError", "DEFAULTS", "PROFILES",
           "DEFAULT_R_CUT", "synthesis_bins", "rdf_target_of", "target_rdf"]


def synthesize(target, n: int, *, method: str = "heck2013", seed: int = 0,
               init: np.ndarray | None = None, callback: Callable[[Progress], None] | None = None,
               allow_unrealizable: bool = False, **options) -> SynthesisResult:
    """Synthesize ``n`` points on the unit torus whose RDF matches ``target``'s (Sec. 4).

    ``target`` is a `bnsampler.spectra.Spectrum` (anything with ``rdf(r, n)``), a callable
    ``g_t(r)``, or an array of g_t on the synthesis bin centres (`synthesis_bins`). ``method``
    selects the optimizer (`bnsampler.methods.available`), all with the same meaning of target,
    n and seed. ``callback(Progress)`` is called once per iteration. A target that fails the
    realizability check (Eq. 5) is refused unless ``allow_unrealizable=True``.

    Options of ``"heck2013"`` (see `DEFAULTS`, the paper's values): ``profile`` (``"paper"``, the
    default, or ``"fast"``: `PROFILES`), ``n_bins``, ``smoothing`` (bins), ``alpha``,
    ``stuck_window``, ``t_start``, ``t_min``, ``max_iterations``, ``time_budget`` (CPU seconds),
    ``r_cut`` (forces and E on [0, r_cut d_hex]; None: all pairs), ``dtype``, ``exact_forces``,
    ``start``, ``far_field`` (``"auto"``, ``"nufft"`` or None: the far field in frequency space
    beside a cut-off, `bnsampler.methods.farfield`), ``far_k``, ``far_weight``, ``far_refresh``,
    ``far_dtype`` (the far field's transform precision, ``"float32"`` or ``"float64"``),
    ``finish`` (None, ``"pairs"`` or ``"far"``: below the temperature ``finish_from`` the run
    goes on by all pairs, or by the far field out to 12 nu_hex, `bnsampler.methods.common.FINISHES`),
    and ``constrain(points)``, which replaces the toroidal wrap after each move. The route taken
    is ``params["route"]`` of the result (``"pairs"``, ``"cells"`` or ``"cells+far"``; with a
    finish, both stages', e.g. ``"cells+far, then pairs"``, and ``params["stages"]``).
    The other methods take their own options (their module's ``DEFAULTS``).

    >>> from bnsampler.spectra import StepSpectrum
    >>> res = synthesize(StepSpectrum(1.0), 64, seed=1, max_iterations=50)
    >>> res.points.shape, bool(res.energy < res.history[0, 1])
    ((64, 2), True)
    >>> synthesize(StepSpectrum(1.0), 64, method="zhou2012", max_iterations=5).params["method"]
    'zhou2012'
    """
    return methods.get_method(method)(target, n, seed=seed, init=init, callback=callback,
                                      allow_unrealizable=allow_unrealizable, **options)
