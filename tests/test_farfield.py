"""The particle-mesh far-field experiment (eval/experiments/farfield.py): its pieces against exact answers."""
import numpy as np
import pytest

from bnsampler import kernels
from bnsampler.methods import common
from bnsampler.rdf import bin_centers
from bnsampler.units import d_hex
from eval.experiments.farfield import OUTER_TAPER, FarField, deposit, gather, mesh_size, smeared_target


def test_deposit_conserves_mass_and_gather_reproduces_constant_fields():
    p = np.random.default_rng(0).random((500, 2))
    p[:3] = [[0.0, 0.0], [1 - 1e-12, 0.5], [0.5, 1 - 1e-12]]  # seams
    rho = deposit(p[:, 0].copy(), p[:, 1].copy(), 32)
    assert abs(rho.sum() - 500) < 1e-9 and rho.min() >= 0
    g = gather(p[:, 0].copy(), p[:, 1].copy(), np.full((32, 32), 3.0), np.full((32, 32), -1.0))
    assert np.allclose(g, [3.0, -1.0])


def test_smeared_target_keeps_polynomials_of_degree_one():
    d = np.linspace(0.05, 0.3, 7)
    assert np.allclose(smeared_target(lambda r: 2.0 + 0 * r, 64, d, d), 2.0)
    # the smear is symmetric, so a linear function of x is kept (r = x on the positive x axis)
    assert np.allclose(smeared_target(lambda r: r, 256, d, 0 * d), d, rtol=2e-3)


@pytest.mark.parametrize("cells, tol", [(8.0, 0.03)])
def test_mesh_far_force_agrees_with_all_pairs(cells, tol):
    """Far force of a smooth f (faded at r_cut and at 0.5) on a jittered set: the mesh against
    the all-pairs kernel with the same table (0.5 % measured; a far kernel cut abruptly at 0.5, as all pairs does, gives several per cent)."""
    n = 2048
    pts = common.start_points(n, np.random.default_rng(1), "jittered")
    rr = bin_centers(n, 0.5)
    k, r_max = common.cutoff_bins(n, n, 4.0)
    w_of = lambda x: common.taper(x, r_max, d_hex(n))  # noqa: E731
    outer = common.taper(rr, 0.5, OUTER_TAPER)
    f = 1e-4 * (1.0 + rr / 0.5 + 0.3 * np.cos(40 * rr))
    ff = FarField(n, r_max, w_of, lambda x: 1.0 + 0 * x, mesh_size(n, cells))
    fi = lambda x: np.interp(x, rr, f)  # noqa: E731
    R = ff.spectrum(pts)
    F = ff.forces(R, pts, fi(ff.taper_radii), fi(ff.far_radii))
    Fp, _ = kernels.forces_and_histogram(pts, f * (1 - w_of(rr)) * outer, 0.5, method="pairs")
    err = np.sqrt(((F - Fp) ** 2).sum(1).mean() / (Fp ** 2).sum(1).mean())
    assert np.isfinite(F).all() and err < tol, err


def test_too_coarse_mesh_is_refused():
    with pytest.raises(ValueError, match="too coarse"):
        FarField(4096, 3.0 * d_hex(4096), lambda x: 0 * x, lambda x: 1 + 0 * x, mesh_size(4096, 1.0))


# ----------------------------------------------------------------------------------------------
# The far field in frequency space (bnsampler.methods.farfield) and its route in the synthesis

from bnsampler import spectra  # noqa: E402
from bnsampler.methods import farfield as spectral  # noqa: E402
from bnsampler.synthesis import SynthesisError, synthesize  # noqa: E402


def _direct_S(p, K):
    k = np.arange(-K, K + 1)
    return np.exp(-2j * np.pi * (p[:, 0, None, None] * k[None, :, None] + p[:, 1, None, None] * k[None, None, :])).sum(0)


@pytest.mark.parametrize("k_max", [2.5, 3.0])  # K odd and even: the half plane's shift differs
def test_nufft_structure_factor_and_power_match_the_direct_sum(k_max):
    n = 150
    p = np.random.default_rng(3).random((n, 2))
    ff = spectral.FarField(n, spectra.StepSpectrum(1.0).power, k_max, eps=1e-12)
    assert ff.K % 2 == (1 if k_max == 2.5 else 0)
    S = ff.structure_factor(p)
    Sd = _direct_S(p, ff.K)
    assert np.abs(S - Sd).max() < 1e-8 * n
    ring, m = ff.ring, ff.m
    Pd = np.abs(Sd) ** 2 / n
    Pbar = np.bincount(ring[ring >= 0], weights=Pd[ring >= 0], minlength=len(m)) / np.maximum(m, 1)
    assert np.allclose(ff.ring_power(S), Pbar, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("target", [spectra.StepSpectrum(1.0), spectra.SinglePeakSpectrum()])
def test_far_gradient_matches_finite_differences(target):
    n = 120
    p = np.random.default_rng(5).random((n, 2))
    ff = spectral.FarField(n, target.power, 3.0, eps=1e-13)
    E, g = ff.energy_and_gradient(p)
    h = 1e-6
    for i in (0, 17, 63):
        for d in (0, 1):
            q = p.copy()
            q[i, d] += h
            Ep = ff.energy(q)
            q[i, d] -= 2 * h
            Em = ff.energy(q)
            fd = (Ep - Em) / (2 * h)
            assert abs(fd - g[i, d]) <= 1e-6 * np.abs(g).max() + 1e-10, (i, d, fd, g[i, d])
    assert E > 0 and g.shape == (n, 2)


def test_far_route_lowers_the_far_energy_on_a_fixed_seed():
    n, target = 2048, spectra.StepSpectrum(1.0)
    res = synthesize(target, n, seed=2, profile="fast", r_cut=3.0, far_field="nufft", far_k=3.0, max_iterations=80)
    assert res.params["far_field"] == "nufft" and res.params["route"] == "cells+far"
    ff = spectral.FarField(n, target.power, res.params["far_k"])
    start = np.random.default_rng(2).random((n, 2))
    E0, E1 = ff.energy(start), ff.energy(res.points)
    assert E1 < 0.05 * E0, (E0, E1)
    E = res.history[:, 1]
    assert res.energy < E[0] and np.mean(E[-10:]) < np.mean(E[:10])
    # the same run without the far field leaves it higher (the term does the work)
    cut = synthesize(target, n, seed=2, profile="fast", r_cut=3.0, far_field=None, max_iterations=80)
    assert E1 < ff.energy(cut.points)


def test_mode_passes_match_their_numpy_formulas():
    """The numba passes over the half plane (ring means; gradient coefficients on the full grid)
    against numpy over the full grid."""
    n, target = 300, spectra.SinglePeakSpectrum()
    p = np.random.default_rng(8).random((n, 2))
    ff = spectral.FarField(n, target.power, 2.0)
    S = ff.structure_factor(p)
    keep = ff.ring >= 0
    Pbar = np.bincount(ff.ring[keep], weights=np.abs(S[keep]) ** 2 / n, minlength=len(ff.m)) / np.maximum(ff.m, 1)
    assert np.allclose(ff.ring_power(S), Pbar, rtol=1e-13, atol=1e-15)
    E, a = ff.ring_coefficients(S)
    coef = np.zeros(S.size, dtype=complex)
    H = np.ascontiguousarray(S[:, ff.K:])
    spectral._gradient_coefficients(H.ravel(), ff._idx, ff._ring, a, ff._kx, ff._ky, ff._full, ff._mirror, coef)
    k = np.arange(-ff.K, ff.K + 1)
    ref = np.where(keep, a[np.maximum(ff.ring, 0)] * S * (k[:, None] + 1j * k[None, :]), 0)
    # the same products up to rounding (a fused multiply-add may round differently)
    assert np.allclose(coef.reshape(S.shape), ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    d = Pbar - ff.t
    assert np.count_nonzero(coef) == np.count_nonzero(ref) and np.isclose(E, np.sum(ff.W * d * d) / ff.M, rtol=1e-12)


@pytest.mark.parametrize("n", [700, 5000])
def test_float32_far_field_agrees_with_float64_to_its_tolerance(n):
    """The float32 transforms give E_far and its gradient within a few times finufft's tolerance
    (relative to E and to the gradient's largest component) of the float64 ones."""
    p = np.random.default_rng(13).random((n, 2))
    power = spectra.StepSpectrum(1.0).power
    f64, f32 = spectral.FarField(n, power, 3.0), spectral.FarField(n, power, 3.0, dtype="float32")
    assert f32.eps >= spectral.EPS["float32"] and f32._coef.dtype == np.complex64
    (E, g), (E32, g32) = f64.energy_and_gradient(p), f32.energy_and_gradient(p)
    assert g32.dtype == np.float64 and np.isfinite(g32).all()
    assert abs(E32 - E) <= 10 * f32.eps * E and np.abs(g32 - g).max() <= 10 * f32.eps * np.abs(g).max()
    assert spectral.single_floor(1000) > spectral.single_floor(10) > 0


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_far_field_is_bit_reproducible(dtype):
    """Repeated evaluations on the same points give the same bits, on every thread count of the
    type 2 (a multithreaded type 1 changed about one call in ten at 40000 points on two cores,
    so 40 calls would all agree by chance with probability below 2 %)."""
    n = 40000
    p = np.random.default_rng(5).random((n, 2))
    ff = spectral.FarField(n, spectra.StepSpectrum(1.0).power, 3.0, dtype=dtype)
    S, (E, g) = ff.structure_factor(p), ff.energy_and_gradient(p)
    for _ in range(20):
        assert np.array_equal(ff.structure_factor(p), S)
        E2, g2 = ff.energy_and_gradient(p)
        assert E2 == E and np.array_equal(g2, g)


def test_far_route_synthesis_is_a_function_of_its_seed():
    n = common.FAR_FROM + 1024
    runs = [synthesize(spectra.StepSpectrum(1.0), n, seed=s, profile="fast", max_iterations=25) for s in (4, 4, 5)]
    assert runs[0].params["route"] == "cells+far"
    np.testing.assert_array_equal(runs[0].points, runs[1].points)
    assert not np.array_equal(runs[0].points, runs[2].points)


def test_bad_far_dtype_is_refused():
    with pytest.raises(ValueError, match="dtype"):
        spectral.FarField(100, spectra.StepSpectrum(1.0).power, 2.0, dtype="float16")


def test_auto_route_by_n_profile_and_target():
    step = spectra.StepSpectrum(1.0)
    # up to ALL_PAIRS_UP_TO points all pairs; beyond, the cell list plus the far field
    r = synthesize(step, 4608, profile="fast", max_iterations=1)
    assert r.params["far_field"] is None and r.params["r_cut"] is None and r.params["route"] == "pairs"
    big = synthesize(step, common.ALL_PAIRS_UP_TO + 2, profile="fast", max_iterations=1)
    assert big.params["far_field"] == "nufft" and big.params["r_cut"] == common.FAR_R_CUT
    assert big.params["far_k"] == common.FAR_K_BOUNDED and big.params["route"] == "cells+far"
    # asked for explicitly below that, the far field reaches out to FAR_K_FULL
    r = synthesize(step, 4608, profile="fast", max_iterations=1, far_field="nufft", r_cut=common.FAR_R_CUT)
    assert r.params["far_k"] == common.FAR_K_FULL and r.params["route"] == "cells+far"
    assert common.resolve_far_k(65536, "auto") == common.FAR_K_BOUNDED
    assert synthesize(step, 4096, profile="fast", max_iterations=1).params["far_field"] is None
    assert synthesize(step, 4608, profile="paper", max_iterations=1).params["route"] == "pairs"
    table = common.rdf_target_of(np.random.default_rng(0).random((8192, 2)))  # no spectrum: no far field
    t = synthesize(table, 8192, profile="fast", max_iterations=1, allow_unrealizable=True)
    assert t.params["far_field"] is None and t.params["r_cut"] is None
    assert spectral.far_power_target(lambda x: 1.0 + 0 * x) is None


@pytest.mark.parametrize("opts, name", [
    (dict(far_field="fft"), "far_field"), (dict(far_k=0.0), "far_k"), (dict(far_k="big"), "far_k"), (dict(far_k=40.0), "far_k"),
    (dict(far_weight=-1.0), "far_weight"), (dict(far_refresh=-0.5), "far_refresh"), (dict(far_dtype="half"), "far_dtype"),
    (dict(far_field="nufft", r_cut=None), "far_field"),
])
def test_bad_far_options_name_the_parameter(opts, name):
    with pytest.raises(SynthesisError, match=name):
        synthesize(spectra.StepSpectrum(1.0), 512, profile="fast", max_iterations=1, **opts)


def test_far_field_refused_for_a_table_target():
    g = common.rdf_target_of(np.random.default_rng(0).random((512, 2)), 3.0)
    with pytest.raises(SynthesisError, match="far_field"):
        synthesize(g, 512, r_cut=3.0, far_field="nufft", max_iterations=1, allow_unrealizable=True)


def test_far_route_runs_for_tabulated_and_dual_targets():
    """Every spectrum class the synthesis accepts reaches the far field, and the run lowers it."""
    n = 512
    tab = spectra.TabulatedSpectrum.from_file(spectra.EXAMPLE_FILE)
    src = synthesize(spectra.StepSpectrum(1.0), n, seed=4, profile="fast", max_iterations=40).points
    dual = spectra.DualSpectrum.from_points(src)
    for target in (tab, dual):
        res = synthesize(target, n, seed=1, profile="fast", r_cut=3.0, far_field="nufft", far_k=3.0,
                         max_iterations=30, allow_unrealizable=True)
        assert res.params["route"] == "cells+far" and np.isfinite(res.points).all()
        ff = spectral.FarField(n, target.power, 3.0)
        assert ff.energy(res.points) < ff.energy(np.random.default_rng(1).random((n, 2)))


def test_benchmark_reference_evaluations_agree_with_the_library():
    """farfield_nufft's full-plane references (numpy passes with one type 2; a two-column type 2)
    give the library's half-plane E_far and gradient, so the timings there compare the same computation."""
    from eval.experiments.farfield_nufft import FullPlane
    n = 700
    p = np.random.default_rng(11).random((n, 2))
    ff = spectral.FarField(n, spectra.StepSpectrum(1.0).power, 3.0, eps=1e-12)
    full = FullPlane(ff)
    E, g = ff.energy_and_gradient(p)
    E2, g2 = full.energy_and_gradient(p)
    g3 = full.two_column_gradient(p)
    assert abs(E2 - E) <= 1e-9 * E and np.allclose(g2, g, rtol=0, atol=1e-9 * np.abs(g).max())
    assert np.allclose(g3, g, rtol=0, atol=1e-9 * np.abs(g).max())
