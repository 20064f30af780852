"""softprop: soft particles in zero-mean oscillating microchannel flows.

Importing the package sets a *passive* default threading layer for numba
(``NUMBA_THREADING_LAYER=workqueue``) and a passive OpenMP wait policy, because
busy-waiting worker threads slow runs on shared 2-core machines by up to ten
times.  Both are defaults only: a value already in the environment wins.
"""
import os as _os

_os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

from softprop.errors import ParameterError, SimulationError  # noqa: E402

__all__ = ["ParameterError", "SimulationError", "__version__"]
