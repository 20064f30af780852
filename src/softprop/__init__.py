"""softprop: soft particles in zero-mean oscillating microchannel flows.

Importing the package changes nothing in the process: no environment variable, no logging level. Where a run
starts from the command line (``softprop.cli.main``), :func:`passive_threads` sets a *passive* default threading
layer for numba (``NUMBA_THREADING_LAYER=workqueue``) and a passive OpenMP wait policy
(``OMP_WAIT_POLICY=PASSIVE``, read by the OpenMP runtime of the lattice kernels when it loads), because
busy-waiting worker threads slow runs on shared 2-core machines by up to ten times; the sweep's worker processes
inherit them. Both are defaults only: a value already in the environment wins. A Python program that runs the
lattice kernels with several threads calls :func:`passive_threads` itself before its first run (or exports the
variables).
"""
__version__ = "0.1.0"

from softprop.errors import ParameterError, SimulationError  # noqa: E402

#: the thread settings softprop defaults to where a run starts (a value in the environment wins)
PASSIVE_THREADS = {"NUMBA_THREADING_LAYER": "workqueue", "OMP_WAIT_POLICY": "PASSIVE"}


def passive_threads(environ=None) -> dict:
    """Set each of :data:`PASSIVE_THREADS` in ``environ`` (default ``os.environ``) that is not set there; returns
    the ones it set (so that a caller can take them back: ``for k in set_: os.environ.pop(k)``).

    Call it before the first run of the process: numba reads ``NUMBA_THREADING_LAYER`` when it is imported (for
    ``os.environ``, a numba imported already gets the layer through ``numba.config``), the OpenMP runtime reads
    ``OMP_WAIT_POLICY`` when it loads.
    """
    import os
    import sys

    env = os.environ if environ is None else environ
    applied = {k: v for k, v in PASSIVE_THREADS.items() if k not in env}
    env.update(applied)
    numba = sys.modules.get("numba") if environ is None else None
    if "NUMBA_THREADING_LAYER" in applied and numba is not None and hasattr(numba, "config"):
        numba.config.THREADING_LAYER = applied["NUMBA_THREADING_LAYER"]
    return applied


__all__ = ["PASSIVE_THREADS", "ParameterError", "SimulationError", "__version__", "passive_threads"]
