"""Pair kernels on the unit torus: distance histograms and the RDF-matching forces (Eq. 8).

These are the whole cost of synthesis and of the RDF-based analysis, so they live in one place
with one backend and one interface (`forces_and_histogram`, `pair_histogram`), and two ways to
find the pairs: all pairs (cost n^2 per call) and a cell list for pairs closer than r_max (cost
linear in n at a fixed number of neighbours; section below the all-pairs kernel). ``method=``
chooses; ``"auto"`` takes the cell list wherever its grid fits (`kernel_method`).

All pairs. Backend choice, measured (eval/bench/bench_kernels.py, result committed beside it):
numba ``parallel=True`` over rows. Every unordered pair is visited once by the circulant schedule
``j = i + k mod n``, ``k = 1..n/2``, which gives every row the same work and splits into two
contiguous runs of ``j``. Each run is processed in three loops so that LLVM vectorises two of
them: (1) distances and bin indices, (2) histogram increments and the table lookup of f, the
only scalar part, (3) the force accumulation, including the reaction ``-F`` on the contiguous
run of ``j``. ``error_model='numpy'`` matters: numba's default Python error model puts a
zero-division check into every division and keeps the loop scalar (6x slower here).

Rows are split into a fixed number of chunks (a function of n only), each with private force
and histogram buffers summed in chunk order at the end: no atomics, and the result is the same
bit for bit whatever the thread count.

Toroidal differences use the minimum image ``d - floor(d + 1/2)``. Pairs at distance >= r_max
(r_max <= 0.5, where an annulus still fits in the unit torus) are neither counted nor forced.
"""
from __future__ import annotations

import types

from .lazy import nb  # lazy numba: imported on the first kernel call
import numpy as np

__all__ = ["pair_histogram", "forces_and_histogram", "kernel_method", "cell_grid", "n_chunks", "METHODS", "warm_up"]

# fastmath=True, chosen by measurement (python -m eval margins --fastmath,
# eval/results/maintenance/margins.md): reassociating the sums lets LLVM vectorise the force
# and histogram loops, which speeds up the float32 all-pairs kernel of the fast profile most.
# The price: the bits of a result depend on the CPU target (vector width, FMA), and even on one
# machine a kernel compiled in the running process can differ in the last bits from the same
# kernel loaded from numba's cache; built without fastmath the kernels give the same bits on
# every target measured and from the cache. So no test depends on the bits of a synthesized
# set or compares kernel results across processes, and the statistical tests take their bounds
# from the spread over seeds and targets (the same report).
_JIT = dict(fastmath=True, error_model="numpy", cache=True)


def n_chunks(n: int) -> int:
    # Enough chunks to balance 2..16 threads; private buffers cost n_chunks * (2n + n_bins) words.
    return int(max(1, min(16, n // 256)))


@nb.njit(inline="always", **_JIT)
def _run(xi, yi, pxs, pys, gxs, gys, ftab, scale, nbf, eps2, h, idx, DX, DY, R2, W, with_force):
    m = pxs.shape[0]
    half = pxs.dtype.type(0.5)
    for k in range(m):
        dx = xi - pxs[k]
        dy = yi - pys[k]
        dx -= np.floor(dx + half)
        dy -= np.floor(dy + half)
        r2 = dx * dx + dy * dy
        # Bin n_bins is the overflow bin (r >= r_max); ftab[n_bins] = 0 so it exerts no force.
        idx[k] = np.int32(min(np.sqrt(r2) * scale, nbf))
        DX[k] = dx
        DY[k] = dy
        R2[k] = max(r2, eps2)  # below eps the force fades linearly to 0 instead of blowing up
    ax = pxs.dtype.type(0.0)
    ay = pxs.dtype.type(0.0)
    if not with_force:
        for k in range(m):
            h[idx[k]] += 1
        return ax, ay
    for k in range(m):
        b = idx[k]
        h[b] += 1
        W[k] = ftab[b]
    for k in range(m):
        w = W[k] / R2[k]
        wx = w * DX[k]
        wy = w * DY[k]
        ax += wx
        ay += wy
        gxs[k] -= wx
        gys[k] -= wy
    return ax, ay


@nb.njit(parallel=True, **_JIT)
def _pairs_kernel(px, py, ftab, n_bins, r_max, nchunk, eps2, with_force):
    n = px.shape[0]
    dt = px.dtype
    scale = dt.type(n_bins / r_max)
    nbf = dt.type(n_bins)
    fx = np.zeros((nchunk, n if with_force else 1), dtype=dt)
    fy = np.zeros((nchunk, n if with_force else 1), dtype=dt)
    hist = np.zeros((nchunk, n_bins + 1), dtype=np.int64)
    ft = np.zeros(n_bins + 1, dtype=dt)
    if with_force:
        ft[:n_bins] = ftab
    half = n // 2
    for c in nb.prange(nchunk):
        i0 = c * n // nchunk
        i1 = (c + 1) * n // nchunk
        h = hist[c]
        gx = fx[c]
        gy = fy[c]
        idx = np.empty(half + 1, dtype=np.int32)
        DX = np.empty(half + 1, dtype=dt)
        DY = np.empty(half + 1, dtype=dt)
        R2 = np.empty(half + 1, dtype=dt)
        W = np.empty(half + 1, dtype=dt)
        for i in range(i0, i1):
            # For even n the pair (i, i + n/2) is reached from both ends: count it from i < n/2 only.
            kmax = half - 1 if (n % 2 == 0 and i >= half) else half
            e = i + kmax + 1
            b1 = min(e, n)
            if with_force:
                ax, ay = _run(px[i], py[i], px[i + 1:b1], py[i + 1:b1], gx[i + 1:b1], gy[i + 1:b1],
                              ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, True)
                if e > n:
                    bx, by = _run(px[i], py[i], px[:e - n], py[:e - n], gx[:e - n], gy[:e - n],
                                  ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, True)
                    ax += bx
                    ay += by
                gx[i] += ax
                gy[i] += ay
            else:
                _run(px[i], py[i], px[i + 1:b1], py[i + 1:b1], gx, gy,
                     ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, False)
                if e > n:
                    _run(px[i], py[i], px[:e - n], py[:e - n], gx, gy,
                         ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, False)
    out = np.zeros((n, 2), dtype=dt)
    if with_force:
        for c in range(nchunk):
            out[:, 0] += fx[c]
            out[:, 1] += fy[c]
    hsum = np.zeros(n_bins, dtype=np.int64)
    for c in range(nchunk):
        hsum += hist[c, :n_bins]
    return out, hsum


def _serial_twin(kernel):
    """The same kernel compiled without threads, under its own name.

    numba's on-disk cache names its files after the function's qualified name and line, and
    its index does not tell a ``parallel=True`` build from a serial one: two dispatchers of one
    Python function share the files, and whichever compiled first is what the other loads (the
    threaded kernel then ran on one thread). A renamed copy of the function gets files of its own.
    """
    f = kernel.py_func
    twin = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_serial", f.__defaults__, f.__closure__)
    twin.__qualname__ = f.__qualname__ + "_serial"
    return nb.njit(**_JIT)(twin)


# Below ~2048 points a parallel launch (thread wake-up, several ms on a loaded machine) costs
# more than the whole pass.
_pairs_kernel_serial = _serial_twin(_pairs_kernel)
SERIAL_BELOW = 2048


# ---------------------------------------------------------------------------------------------
# Cell list: only pairs closer than r_max, found through a uniform m x m grid of cells of side
# >= r_max / REACH. Points are sorted by cell (a counting sort, row-major). Half shell: each cell
# is paired with itself and with a fixed forward half of its (2 REACH + 1)^2 - 1 neighbour cells
# (same row ox = 1..REACH; rows oy = 1..REACH, ox = -REACH..REACH), so that every unordered cell
# pair, and every unordered point pair, is visited exactly once (m >= 2 REACH + 1 makes the
# offsets distinct mod m). The cell's points and those of its forward cells are gathered into one
# contiguous buffer; each point of the cell runs the three loops of the all-pairs kernel (`_run`:
# distances and bins vectorised; histogram and table of f scalar; force on i and reaction -F
# vectorised) over the buffer entries after its own (the pairs i < j in the cell, then the forward
# cells), passed as slices: a loop over ``range(a + 1, nbuf)`` instead is not vectorised. The
# buffer's reactions are added to the points once per cell.
#
# Threads without atomics: a cell writes forces in its own row and the next REACH rows. The rows
# are split into stripes of >= REACH rows (an even count, a function of m and REACH only); even
# stripes run in parallel, then odd ones, so no force is written by two threads at once, and each
# F_i is summed in a fixed order (stripes, cells, buffer): the same bits for any thread count.
# REACH 2 was measured against 1 and 3 (fewer candidates per point against more gathering), and
# the half shell against the full shell (each pair from both ends): eval/results/kernels/bench_cells.md.

REACH = 2


@nb.njit(**_JIT)
def _cell_sort(px, py, m, sx, sy):
    """Counting sort of the points by cell; fills sx, sy (wrapped to [0, 1)); returns (order, start, max per cell)."""
    n = px.shape[0]
    nc = m * m
    cell = np.empty(n, dtype=np.int64)
    start = np.zeros(nc + 1, dtype=np.int64)
    for i in range(n):
        u = px[i] - np.floor(px[i])
        v = py[i] - np.floor(py[i])
        c = min(int(v * m), m - 1) * m + min(int(u * m), m - 1)
        cell[i] = c
        start[c + 1] += 1
    cmax = 0
    for c in range(nc):
        cmax = max(cmax, start[c + 1])
        start[c + 1] += start[c]
    pos = start[:nc].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        k = pos[c]
        pos[c] = k + 1
        order[k] = i
        sx[k] = px[i] - np.floor(px[i])
        sy[k] = py[i] - np.floor(py[i])
    return order, start, cmax


def n_stripes(m: int, reach: int = REACH) -> int:
    """Row stripes of the cell kernel: an even number (or 1) of stripes of >= ``reach`` rows."""
    s = max(1, min(32, m // reach))
    return s - s % 2 if s > 1 else 1


@nb.njit(parallel=True, **_JIT)
def _cells_kernel(sx, sy, start, m, reach, ftab, n_bins, r_max, eps2, with_force, nstripe, cmax):
    n = sx.shape[0]
    dt = sx.dtype
    scale = dt.type(n_bins / r_max)
    nbf = dt.type(n_bins)
    fx = np.zeros(n if with_force else 1, dtype=dt)
    fy = np.zeros(n if with_force else 1, dtype=dt)
    hist = np.zeros((nstripe, n_bins + 1), dtype=np.int64)
    ft = np.zeros(n_bins + 1, dtype=dt)
    if with_force:
        ft[:n_bins] = ftab
    maxnb = (1 + 2 * reach * (reach + 1)) * cmax  # the cell and its forward cells
    for phase in range(2):
        for t in nb.prange((nstripe - phase + 1) // 2):
            s = 2 * t + phase
            h = hist[s]
            BX = np.empty(maxnb, dtype=dt)
            BY = np.empty(maxnb, dtype=dt)
            GX = np.empty(maxnb, dtype=dt)
            GY = np.empty(maxnb, dtype=dt)
            BJ = np.empty(maxnb, dtype=np.int64)
            idx = np.empty(maxnb, dtype=np.int32)
            DX = np.empty(maxnb, dtype=dt)
            DY = np.empty(maxnb, dtype=dt)
            R2 = np.empty(maxnb, dtype=dt)
            W = np.empty(maxnb, dtype=dt)
            for cy in range(s * m // nstripe, (s + 1) * m // nstripe):
                for cx in range(m):
                    a0 = start[cy * m + cx]
                    na = start[cy * m + cx + 1] - a0
                    if na == 0:
                        continue
                    nbuf = 0
                    for oy in range(reach + 1):
                        row = ((cy + oy) % m) * m
                        for ox in range(-reach if oy > 0 else 0, reach + 1):
                            c = row + (cx + ox + m) % m
                            for j in range(start[c], start[c + 1]):
                                BX[nbuf] = sx[j]
                                BY[nbuf] = sy[j]
                                BJ[nbuf] = j
                                nbuf += 1
                    if not with_force:
                        for a in range(na):
                            _run(BX[a], BY[a], BX[a + 1:nbuf], BY[a + 1:nbuf], GX, GY,
                                 ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, False)
                        continue
                    for k in range(nbuf):
                        GX[k] = 0
                        GY[k] = 0
                    for a in range(na):  # pairs (a, k > a): the rest of the cell, then its forward cells
                        ax, ay = _run(BX[a], BY[a], BX[a + 1:nbuf], BY[a + 1:nbuf], GX[a + 1:nbuf], GY[a + 1:nbuf],
                                      ft, scale, nbf, eps2, h, idx, DX, DY, R2, W, True)
                        GX[a] += ax
                        GY[a] += ay
                    for k in range(nbuf):
                        fx[BJ[k]] += GX[k]
                        fy[BJ[k]] += GY[k]
    hsum = np.zeros(n_bins, dtype=np.int64)
    for s in range(nstripe):
        hsum += hist[s, :n_bins]
    return fx, fy, hsum


_cells_kernel_serial = _serial_twin(_cells_kernel)


@nb.njit(**_JIT)
def _unsort(fx, fy, order):
    """Forces from sorted order back to the caller's, as an (n, 2) float64 array."""
    out = np.empty((order.shape[0], 2), dtype=np.float64)
    for k in range(order.shape[0]):
        out[order[k], 0] = fx[k]
        out[order[k], 1] = fy[k]
    return out


def cell_grid(n: int, r_max: float, reach: int = REACH) -> int:
    """Cells per side of the grid for pairs closer than ``r_max``; 0 if all pairs must be visited.

    Cells have side >= r_max / reach (with a margin of 1e-6 for rounding), at most about
    2 sqrt(n) per side (smaller cells than that only add empty ones), and there must be at least
    2 reach + 1 per side so that a point's neighbour cells are distinct.
    """
    m = int(np.floor(reach / (r_max * (1.0 + 1e-6))))
    m = min(m, max(2 * reach + 1, 2 * int(np.sqrt(n)) + 1), 4096)
    return m if m >= 2 * reach + 1 else 0


def _split(points: np.ndarray, dtype) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError(f"points must be an (n, 2) array with n >= 2, got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("points must be finite")
    return np.ascontiguousarray(p[:, 0], dtype=dtype), np.ascontiguousarray(p[:, 1], dtype=dtype)


def _check(n_bins: int, r_max: float, method: str) -> None:
    if not 0.0 < r_max <= 0.5:
        raise ValueError(f"r_max must be in (0, 0.5], got {r_max}")
    if not 1 <= n_bins <= 1 << 24:
        raise ValueError(f"n_bins must be in [1, 2^24], got {n_bins}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")


METHODS = ("auto", "pairs", "cells")


def kernel_method(n: int, r_max: float, method: str = "auto") -> str:
    """``"cells"`` or ``"pairs"``: which kernel a call with these arguments runs.

    ``"auto"`` and ``"cells"`` take the cell list whenever its grid has at least 2 REACH + 1
    cells per side (r_max below REACH / (2 REACH + 1), 0.4 at REACH 2), otherwise all pairs.
    """
    if method == "pairs" or cell_grid(n, r_max, REACH) == 0:
        return "pairs"
    return "cells"


def _run_kernel(points, ftab, n_bins: int, r_max: float, dtype, eps2: float, with_force: bool,
                method: str):
    n = len(points)
    if kernel_method(n, r_max, method) == "pairs":
        px, py = _split(points, dtype)
        k = _pairs_kernel_serial if n < SERIAL_BELOW else _pairs_kernel
        return k(px, py, ftab, n_bins, r_max, n_chunks(n), eps2, with_force)
    px, py = _split(points, np.float64)  # cells are assigned in float64, distances in dtype
    m = cell_grid(n, r_max, REACH)
    sx = np.empty(n, dtype=dtype)
    sy = np.empty(n, dtype=dtype)
    order, start, cmax = _cell_sort(px, py, m, sx, sy)
    k = _cells_kernel_serial if n < SERIAL_BELOW else _cells_kernel
    fx, fy, h = k(sx, sy, start, m, REACH, ftab, n_bins, r_max, eps2, with_force, n_stripes(m, REACH), cmax)
    return (_unsort(fx, fy, order) if with_force else None), h


def pair_histogram(points: np.ndarray, n_bins: int, r_max: float = 0.5, *, method: str = "auto") -> np.ndarray:
    """Counts of unordered point pairs by toroidal distance in ``n_bins`` bins on [0, r_max).

    Pairs at distance >= ``r_max`` are not counted; ``r_max`` must be in (0, 0.5].
    Distances are computed in float64. ``method``: see `forces_and_histogram`.

    >>> import numpy as np
    >>> int(pair_histogram(np.array([[0.1, 0.1], [0.83, 0.1]]), 10).argmax())  # 0.27 apart via the seam
    5
    """
    _check(n_bins, r_max, method)
    return _run_kernel(points, np.zeros(1), int(n_bins), float(r_max), np.float64, 0.0, False, method)[1]


def forces_and_histogram(points: np.ndarray, f_table: np.ndarray, r_max: float = 0.5,
                         *, dtype=np.float64, eps: float | None = None,
                         method: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Forces of Eq. (8), ``F_i = sum_j f(r_ij) d_ij / r_ij^2``, and the pair histogram, in one pass.

    ``f_table[b]`` is f on distance bin ``b`` of ``len(f_table)`` bins over [0, r_max); pairs
    beyond ``r_max`` exert no force and are not counted. Below ``eps`` (default 1e-3 / sqrt(n), a
    thousandth of the point spacing) ``r^2`` is clamped to ``eps^2``, so coincident points exert
    no force and near-coincident ones a bounded one. ``dtype`` (float32 or float64) is the
    arithmetic precision. ``method``: ``"pairs"`` visits all n(n-1)/2 pairs; ``"cells"`` only
    those in neighbouring cells of a grid of side >= r_max / REACH (linear cost in n for a fixed
    number of neighbours); ``"auto"`` (default) the cell list wherever its grid fits
    (`kernel_method`). Both give the same histogram and the same forces up to rounding.
    Returns ``(forces (n, 2) float64, histogram int64)``.

    >>> import numpy as np
    >>> p = np.random.default_rng(0).random((500, 2))
    >>> f = np.linspace(1.0, 0.0, 20)
    >>> Fc, hc = forces_and_histogram(p, f, 0.05, method="cells")
    >>> Fp, hp = forces_and_histogram(p, f, 0.05, method="pairs")
    >>> bool((hc == hp).all()), bool(np.allclose(Fc, Fp, rtol=0, atol=1e-9 * abs(Fp).max()))
    (True, True)
    """
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    ftab = np.ascontiguousarray(f_table, dtype=dtype)
    _check(len(ftab), r_max, method)
    if not np.all(np.isfinite(ftab)):
        raise ValueError("f_table must be finite")
    n = len(points)
    if eps is None:
        eps = 1e-3 / np.sqrt(max(n, 1))
    F, h = _run_kernel(points, ftab, len(ftab), float(r_max), dtype, dtype.type(eps * eps), True, method)
    return F.astype(np.float64, copy=False), h


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel variant: all pairs and the cell list,
    serial and threaded, forces in float32 and float64 and the float64 histogram, so that no
    timed call pays for it (the benchmarks call this first)."""
    for n in (64, 2 * SERIAL_BELOW):
        p = np.random.default_rng(0).random((n, 2))
        for r_max in (0.5, 0.2):  # all pairs; the cell list (a grid of 10 cells per side)
            pair_histogram(p, 16, r_max)
            for dtype in (np.float32, np.float64):
                forces_and_histogram(p, np.zeros(16), r_max, dtype=dtype)
