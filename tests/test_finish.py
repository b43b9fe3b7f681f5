"""The finishing route of the synthesis (``finish``): the cold end of the schedule by a route that
sees every pair distance, after the warm part on a cheaper one."""
from __future__ import annotations

import numpy as np
import pytest

from bnsampler.methods import rdf_error
from bnsampler.methods.common import SynthesisError
from bnsampler.spectra import StepSpectrum
from bnsampler.synthesis import synthesize

N = 2048
CHEAP = dict(r_cut=4.0, far_field=None)  # a cut-off that leaves the RDF beyond 4 d_hex free


@pytest.fixture(scope="module")
def runs():
    step = StepSpectrum(1.0)
    seen = []
    cheap = synthesize(step, N, seed=3, profile="fast", **CHEAP)
    finished = synthesize(step, N, seed=3, profile="fast", finish="pairs", finish_from=0.01,
                          callback=seen.append, **CHEAP)
    return step, cheap, finished, seen


def test_the_stages_run_in_order_and_are_reported(runs):
    _, cheap, fin, seen = runs
    first, second = fin.params["stages"]
    assert fin.params["route"] == "cells, then pairs"
    assert (first["route"], second["route"]) == ("cells", "pairs")
    assert fin.iterations == first["iterations"] + second["iterations"] == len(fin.history)
    T = fin.history[:, 0]
    # the first stage's last row may carry its final lowering (alpha = 0.8) below finish_from
    assert np.all(T[:first["iterations"]] >= 0.8 * 0.01) and np.all(T[first["iterations"]:] <= 0.01 + 1e-12)
    assert [p.iteration for p in seen] == list(range(fin.iterations))  # one count across both stages
    assert fin.params["t_start"] == 1.0 and fin.params["finish"] == "pairs"


def test_the_finish_brings_the_far_rdf_to_the_target(runs):
    """The cheap route leaves g free beyond its cut-off; the all-pairs finish matches it on the
    whole [0, 0.5] (Heck et al.'s E over all pairs), from the cheap run's own start."""
    step, cheap, fin, _ = runs
    e_cheap, e_fin = rdf_error(cheap.points, step), rdf_error(fin.points, step)
    # e_fin / e_cheap over seeds 0-9: 0.32-0.41 on the host, 0.30-0.40 with NUMBA_CPU_NAME=generic
    assert e_fin < 0.8 * e_cheap, (e_cheap, e_fin)


def test_the_first_stage_is_the_cheap_run_cut_at_finish_from():
    """Same seed and options: the first stage is the cheap route's run stopped at finish_from."""
    step = StepSpectrum(1.0)
    fin = synthesize(step, 512, seed=1, profile="fast", finish="pairs", finish_from=0.05, **CHEAP)
    cut = synthesize(step, 512, seed=1, profile="fast", t_min=0.05, **CHEAP)
    assert fin.params["stages"][0]["iterations"] == cut.iterations
    np.testing.assert_array_equal(fin.history[:cut.iterations], cut.history)


def test_budgets_bound_both_stages():
    fin = synthesize(StepSpectrum(1.0), 512, seed=0, profile="fast", finish="pairs", max_iterations=30, **CHEAP)
    assert fin.iterations <= 30


@pytest.mark.parametrize("opts, name", [
    (dict(finish="all"), "finish"),
    (dict(finish="pairs", finish_from=2.0), "finish_from"),
    (dict(finish="pairs", finish_from=1e-4), "finish_from"),
])
def test_bad_finish_options_name_the_parameter(opts, name):
    with pytest.raises(SynthesisError, match=name):
        synthesize(StepSpectrum(1.0), 256, profile="fast", **opts)


def test_a_far_finish_needs_a_cut_off():
    """``finish="far"`` adds the far field to the cut-off; at all pairs there is none to add."""
    with pytest.raises(SynthesisError, match="r_cut"):
        synthesize(StepSpectrum(1.0), 256, profile="fast", finish="far", r_cut=None, max_iterations=40)
