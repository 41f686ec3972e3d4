"""Keep BLAS on one thread while a run flies.

A run's matrices are tiny (the pilot's discretisation, a few 10×10 products), but
OpenBLAS hands even these to its worker threads, which then busy-wait for their next job
for a long while (~0.1 s). During a run that means a second core spinning beside JSBSim:
measured on this 2-core machine, a pitch run took 1.9 s of CPU per second of wall time,
and two runs side by side (a two-worker sweep) slowed each other down. One thread is
also faster for matrices this small.

scipy brings its own OpenBLAS, which the pilot's discretisation (``scipy.linalg.expm``) uses
later in the run; it must be loaded before the pools are listed. The library itself is loaded
(:func:`_load_scipy_blas`), not ``scipy.linalg``, which costs ~0.3 s to import and which a run
with nothing to discretise (an exact delay, a static pilot) never needs: when the run imports
``scipy.linalg``, the dynamic loader hands it the library already loaded, and limited.

The limit is process-wide (BLAS has no per-thread setting): runs in several threads of
one process share it, and the first to finish restores the old count. pitl's own
workers (local pool, ``--dask-local``) are single-threaded processes.
"""

from __future__ import annotations

import ctypes
import importlib.util
from contextlib import AbstractContextManager, nullcontext
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=1)
def _controller():
    _load_scipy_blas()  # scipy's own BLAS, before looking for BLAS libraries
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _load_scipy_blas() -> None:
    """Load the OpenBLAS of scipy's wheel (``scipy.libs``) without importing scipy.

    A scipy without that library (built against a system BLAS) is imported instead, which
    loads its BLAS the ordinary way.
    """
    spec = importlib.util.find_spec("scipy")  # finds the package, imports nothing
    if spec is None or spec.origin is None:
        return
    for library in sorted((Path(spec.origin).parent.parent / "scipy.libs").glob("libscipy_openblas*.so*")):
        ctypes.CDLL(str(library))
        return
    import scipy.linalg  # noqa: F401


def one_blas_thread() -> AbstractContextManager:
    """A context manager that limits every loaded BLAS library to one thread, then restores.

    The controller is built once per process (~1 ms); entering costs ~15 µs. Where every
    library is on one thread already (none loaded, or limited for good, as in a sweep's
    set-up process: :mod:`sim.sweep.reuse`), nothing is set: in a forked process, setting
    OpenBLAS's thread count (even to one) starts its threads again, which then spin.
    """
    controller = _controller()
    if all(lib.num_threads == 1 for lib in controller.lib_controllers):
        return nullcontext()
    return controller.limit(limits=1, user_api="blas")
