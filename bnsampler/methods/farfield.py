"""The far field of the synthesis in frequency space: ring-averaged low-frequency power against P_t.

By Eq. (3) and (15) the RDF and the radial spectrum are a Hankel pair, so the part of g(r) beyond
a cell list's cut-off (its far field) is fixed by the fine structure of P(nu) at low
frequencies, which a non-uniform FFT computes for all points at once. With the structure factor
``S(k) = sum_j exp(-2 pi i k . x_j)`` at the integer frequencies ``0 < |k| <= K`` of the unit
torus, ``P(k) = |S(k)|^2 / n``, the rings ``rho = round(|k|)`` with ``m_rho`` modes each and the
ring means ``Pbar_rho`` and ``t_rho`` of P and of the target P_t, the far energy is

    E_far = (1 / M) sum_rho m_rho (Pbar_rho - t_rho)^2,       M = sum_rho m_rho,

and its gradient is exact: with ``a(k) = dE_far / dP(k) = 2 (Pbar_rho - t_rho) / M``,

    dE_far / dx_j = -(4 pi / n) Im sum_k a(k) k S(k) exp(+2 pi i k . x_j),

one type-1 transform (S) and one type-2 transform: the modes pair up as (k, -k) with
``S(-k) = conj S(k)``, so each component's sum is purely imaginary and one transform of
``a(k) (k_x + i k_y) S(k)`` gives both. The type 1 covers the half plane k_y >= 0 only (its
strengths shift k_y to start at 0), the type 2 the full grid. The points are centred on the
origin (``2 pi x - pi``), which leaves |S| and every product ``S(k) exp(2 pi i k.x_j)`` as they
are. The transforms are finufft's (`FarField`), in float32 or float64 (``dtype``); the choices
against a direct sum, the full plane, the precisions and finufft's settings are measured in
eval/results/synthesis/farfield_nufft.md.

`FarField` holds the plans and the ring tables of one run; `far_power_target` gives a target's
P_t (a Spectrum's ``power``), or None for a g_t given as a callable or a table. The passes over
the modes between the two transforms (ring means, coefficients) are one numba kernel each.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..lazy import nb
from ..units import nu_hex

__all__ = ["FarField", "far_power_target", "ring_tables", "single_floor", "DTYPES", "EPS"]

UPSAMPLING = 1.25  # finufft's upsampling factor, measured in eval/results/synthesis/farfield_nufft.md
# finufft's threads for the type-2 transform: 0 = all cores (finufft's default); on two cores two
# threads take less wall time than one (eval/results/synthesis/farfield_nufft.md). The type-1
# transform runs on one thread: finufft's threads add their subgrids in the order they finish, so
# the structure factor's rounding, and through the annealing the whole set, would change from run
# to run; on one thread a seed gives the same set every time.
THREADS = 0
TYPE1_THREADS = 1
DTYPES = {"float64": "complex128", "float32": "complex64"}  # transform precision -> finufft dtype
# finufft tolerance per precision: double far below the forces' own error; single at what finufft
# reaches in float32 with upsampling 1.25 (eval/results/synthesis/farfield_nufft.md)
EPS = {"float64": 1e-6, "float32": 1e-4}
_JIT = dict(cache=True, error_model="numpy")


@nb.njit(**_JIT)
def _ring_means(H, idx, ring, weight, counts, n):
    """Mean of ``|S(k)|^2 / n`` over each ring from the half plane ``H`` (flat): the kept modes
    ``idx`` with rings ``ring``, ``weight`` 2 for k_y > 0 (the mode and its mirror), 1 on k_y = 0."""
    out = np.zeros(counts.shape[0])
    for j in range(idx.shape[0]):
        s = H[idx[j]]
        re, im = np.float64(s.real), np.float64(s.imag)
        out[ring[j]] += weight[j] * (re * re + im * im) / n
    for r in range(out.shape[0]):
        out[r] /= max(counts[r], 1)
    return out


@nb.njit(**_JIT)
def _gradient_coefficients(H, idx, ring, factor, kx, ky, full, mirror, coef):
    """``coef[k] = factor[ring] S(k) (k_x + i k_y)`` on the full grid (flat, in place) from the
    half plane ``H``: mode ``full[j]`` and, for k_y > 0 (``mirror[j] >= 0``), its mirror -k with
    ``S(-k) = conj S(k)``."""
    for j in range(idx.shape[0]):
        s = H[idx[j]] * factor[ring[j]]
        c = s * complex(kx[j], ky[j])
        coef[full[j]] = c
        if mirror[j] >= 0:
            coef[mirror[j]] = -np.conj(s) * complex(kx[j], ky[j])


@nb.njit(**_JIT)
def _half_plane_strengths(y, s, out):
    """``out = exp(-i s y)``: the strengths that shift the half plane's k_y by ``s`` (in place)."""
    for j in range(y.shape[0]):
        out[j] = complex(math.cos(s * y[j]), -math.sin(s * y[j]))


def far_power_target(target) -> Callable[[np.ndarray, int], np.ndarray] | None:
    """``P_t(nu, n)`` of a synthesis target with a spectrum (`bnsampler.spectra`: step,
    single-peak, tabulated, dual), or None for a callable or a table of g_t (no spectrum to match).

    >>> from bnsampler.spectra import StepSpectrum
    >>> P = far_power_target(StepSpectrum(1.0))
    >>> P(np.array([10.0, 40.0]), 4096).tolist(), far_power_target(np.ones(8)) is None
    ([0.0, 1.0], True)
    """
    return target.power if hasattr(target, "power") else None


def ring_tables(K: int, k_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mode grid ``-K..K`` squared: ``(ring index per mode or -1 outside, ring counts, |k|)``.

    The modes kept are ``0 < |k| <= k_max``; ring ``rho = round(|k|)``.

    >>> ring, m, _ = ring_tables(2, 2.0)
    >>> m.tolist(), int((ring >= 0).sum())
    ([0, 8, 4], 12)
    """
    k = np.arange(-K, K + 1, dtype=np.float64)
    kk = np.hypot(k[:, None], k[None, :])
    ring = np.rint(kk).astype(np.int64)
    ring[(kk == 0) | (kk > k_max)] = -1
    m = np.bincount(ring[ring >= 0], minlength=int(ring.max()) + 1)
    return ring, m, kk


class FarField:
    """Ring-averaged power of the modes ``0 < |k| <= k_max`` against P_t, with its exact gradient.

    Parameters
    ----------
    n : int
        Number of points.
    power : callable
        ``power(nu, n)``, the target P_t at absolute frequencies (`far_power_target`).
    k_max : float
        Largest frequency kept, in units of nu_hex.
    eps : float, optional
        finufft's relative tolerance (default `EPS` of the precision); in single precision at
        least `single_floor` (``K``).
    decay : float
        Ring weight exponent: ring ``rho`` weighs ``m_rho (nu_hex / rho)^decay``.
    threads : int, optional
        finufft's threads for the type-2 transform (default `THREADS`); the type-1 transform
        runs on `TYPE1_THREADS` (one), so that a set is a pure function of its seed.
    dtype : {"float64", "float32"}
        Precision of the transforms (coordinates and structure factor); sums over the modes are
        taken in float64 either way.
    """

    def __init__(self, n: int, power: Callable, k_max: float, eps: float | None = None, decay: float = 2.0,
                 threads: int | None = None, dtype: str = "float64"):
        import finufft  # imported with the far field only
        if dtype not in DTYPES:
            raise ValueError(f"far field: dtype must be one of {list(DTYPES)}, got {dtype!r}")
        self.n = int(n)
        self.k_abs = float(k_max) * nu_hex(self.n)
        self.K = K = max(1, int(math.floor(self.k_abs)))
        self.ring, self.m, kk = ring_tables(K, self.k_abs)
        keep = self.ring >= 0
        t_mode = np.zeros_like(kk)
        t_mode[keep] = np.asarray(power(kk[keep], self.n), dtype=np.float64)
        if not np.all(np.isfinite(t_mode)):
            raise ValueError("far field: the target power P_t is not finite at every mode")
        self.t = np.bincount(self.ring[keep], weights=t_mode[keep], minlength=len(self.m)) / np.maximum(self.m, 1)
        rho = np.maximum(np.arange(len(self.m), dtype=np.float64), 1.0)
        self.W = self.m * (nu_hex(self.n) / rho) ** decay   # ring weights m_rho (nu_hex / rho)^decay
        self.M = float(self.m.sum())
        self.keep = keep
        # The half plane k_y >= 0 (S(-k) = conj S(k) gives the rest): the kept modes there, flat in
        # the (2K+1, K+1) array [kx + K, ky], their rings, weights, and flat places on the full grid.
        i, ky = np.nonzero(self.ring[:, K:] >= 0)
        self._idx = i * (K + 1) + ky
        self._ring = self.ring[i, K + ky]
        self._weight = np.where(ky > 0, 2.0, 1.0)
        self._kx, self._ky = (i - K).astype(np.float64), ky.astype(np.float64)
        self._full = i * (2 * K + 1) + (K + ky)
        self._mirror = np.where(ky > 0, (2 * K - i) * (2 * K + 1) + (K - ky), -1)
        self.dtype = np.dtype(dtype)
        cdt = np.dtype(DTYPES[dtype])
        self._coef = np.zeros(kk.shape, dtype=cdt)
        eps = EPS[dtype] if eps is None else float(eps)
        if self.dtype == np.float32:
            eps = max(eps, EPS["float32"], single_floor(K))
        self.eps = float(eps)
        # upsampling 1.25, not 2: the smaller FFT outweighs the wider kernel at every size measured;
        # 2 where the tolerance is below what 1.25 reaches (finufft: about 1e-8)
        up = UPSAMPLING if eps >= 1e-8 else 2.0
        kw = dict(eps=self.eps, dtype=cdt.name, upsampfac=up, nthreads=int(THREADS if threads is None else threads))
        # type 1 on (2K+1, K+1) modes with k_y shifted by s: strengths exp(-i s y), k_y = k_y' + s
        self._shift = (K + 1) // 2
        self._p1 = finufft.Plan(1, (2 * K + 1, K + 1), 1, isign=-1, **{**kw, "nthreads": TYPE1_THREADS})
        self._p2 = finufft.Plan(2, kk.shape, 1, isign=1, **kw)
        self._strengths = np.empty(self.n, dtype=cdt)
        self.evaluations = 0

    def _half_plane(self, points: np.ndarray) -> np.ndarray:
        """The structure factor of the points centred on the origin (coordinates ``2 pi x - pi``),
        on the half plane: ``(2K+1, K+1)`` as ``[kx + K, ky]``. Its |S| and every product
        ``S(k) exp(i k.x_j)`` equal the uncentred ones, so the energy and gradient need no sign."""
        x = np.ascontiguousarray(2.0 * np.pi * points[:, 0] - np.pi, dtype=self.dtype)
        y = np.ascontiguousarray(2.0 * np.pi * points[:, 1] - np.pi, dtype=self.dtype)
        self._p1.setpts(x, y)
        self._xy = (x, y)
        _half_plane_strengths(y, float(self._shift), self._strengths)
        return self._p1.execute(self._strengths)

    def structure_factor(self, points: np.ndarray) -> np.ndarray:
        """``S(k) = sum_j exp(-2 pi i k . x_j)`` on the ``(2K+1, 2K+1)`` grid ``[kx + K, ky + K]`` (complex128)."""
        K = self.K
        S = np.empty((2 * K + 1, 2 * K + 1), dtype=np.complex128)
        S[:, K:] = self._half_plane(points)
        S[:, :K] = np.conj(S[::-1, :K:-1])
        sign = 1.0 - 2.0 * (np.arange(2 * K + 1) % 2)  # the centring's (-1)^(kx + ky), K's parity cancels
        return S * sign[:, None] * sign[None, :]

    def _ring_power_half(self, H: np.ndarray) -> np.ndarray:
        return _ring_means(H.reshape(-1), self._idx, self._ring, self._weight, self.m, float(self.n))

    def ring_power(self, S: np.ndarray) -> np.ndarray:
        """Mean of ``P(k) = |S(k)|^2 / n`` over each ring (ring 0 empty: 0), from the full grid ``S``."""
        return self._ring_power_half(np.ascontiguousarray(S[:, self.K:]))

    def energy(self, points: np.ndarray) -> float:
        """E_far of ``points`` (no gradient)."""
        return self.ring_energy(self._ring_power_half(self._half_plane(points)))[0]

    def ring_energy(self, Pbar: np.ndarray) -> tuple[float, np.ndarray]:
        """``(E_far, a)`` from the ring means ``Pbar``: ``a[rho] = dE_far / dP(k)`` on ring rho."""
        d = Pbar - self.t
        return float(np.sum(self.W * d * d) / self.M), (2.0 / self.M) * d * self.W / np.maximum(self.m, 1)

    def ring_coefficients(self, S: np.ndarray) -> tuple[float, np.ndarray]:
        """``(E_far, a)`` from the full-grid structure factor ``S`` (`ring_energy` of its ring means)."""
        return self.ring_energy(self.ring_power(S))

    def energy_and_gradient(self, points: np.ndarray) -> tuple[float, np.ndarray]:
        """``(E_far, dE_far/dx)`` of ``points``, the gradient an ``(n, 2)`` float64 array."""
        H = self._half_plane(points)
        E, a = self.ring_energy(self._ring_power_half(H))
        # A_x + i A_y with A = sum aS k e^{ik.x} purely imaginary (module docstring): i Im A_x - Im A_y
        _gradient_coefficients(H.reshape(-1), self._idx, self._ring, a, self._kx, self._ky, self._full,
                               self._mirror, self._coef.reshape(-1))
        self._p2.setpts(*self._xy)
        c = self._p2.execute(self._coef)
        grad = np.empty((len(c), 2))
        grad[:, 0] = c.imag
        grad[:, 1] = -c.real
        grad *= -4.0 * np.pi / self.n
        self.evaluations += 1
        return E, grad


def single_floor(K: int) -> float:
    """The smallest tolerance finufft accepts in single precision for ``2K+1`` modes a side
    (its rounding limit, about float32's epsilon times K), with a margin of 2."""
    return 2.0 * float(np.finfo(np.float32).eps) * K
