"""bnsampler: blue noise sampling with controlled aliasing.

Heck, Schlömer & Deussen, "Blue Noise Sampling with Controlled Aliasing", ACM TOG 32(3), 2013.
Point sets are ``(n, 2)`` float64 arrays in [0, 1)^2 on the unit torus.

Importing the package sets ``OMP_WAIT_POLICY=PASSIVE`` unless it is already set: the threaded
kernels run on numba's OpenMP layer, whose idle threads otherwise spin, and on a machine where
another process holds a core the kernels then run several times slower than on one thread
(eval/results/kernels/bench_threads.md). It takes effect if OpenMP has not been started yet.
"""
import os as _os

if not _os.environ.get("BNSAMPLER_KEEP_OMP_WAIT_POLICY"):
    _os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
