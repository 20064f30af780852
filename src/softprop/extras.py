"""The optional parts of softprop and the packages each one needs (``pip install 'softprop[EXTRA]'``).

A bare ``pip install softprop`` runs the Stokesian models (minimal model, ring, capsule, the RBC in unbounded
flow), the walled slit Stokes engine, the theory, ``softprop sort`` and sweeps in one process. The extras add:

==========  ==========================  =====================================================================
extra       packages                    what needs them
==========  ==========================  =====================================================================
``lbm``     lbmpy, pystencils           the walled lattice-Boltzmann channel (``softprop run rbc``, engine lbm)
``sweep``   dask, distributed           sweeps on several processes or a cluster (``--workers N``,
                                        ``--scheduler``); without it a sweep runs its points one by one
``design``  optuna                      the verification study of ``softprop design``
``all``     all of the above
==========  ==========================  =====================================================================

:func:`require` turns a missing package into one line naming the extra (a :class:`MissingExtraError`, which the
command line prints and exits 2 on, like any :class:`~softprop.errors.ParameterError`). Nothing here imports
the optional packages: :func:`available` only looks them up.
"""
from __future__ import annotations

import importlib.util

from softprop.errors import ParameterError

#: extra -> the top-level modules it installs
EXTRAS = {"lbm": ("lbmpy", "pystencils"), "sweep": ("dask", "distributed"), "design": ("optuna",)}

#: extra -> what needs it (for the message)
PURPOSE = {"lbm": "the walled lattice-Boltzmann channel (engine=lbm)",
           "sweep": "a sweep on several worker processes or a Dask cluster",
           "design": "the verification study of softprop design"}


class MissingExtraError(ParameterError):
    """An optional package is not installed; the message names the extra that brings it."""

    def __init__(self, extra: str, missing: list[str]):
        self.name = extra
        self.extra = extra
        self.missing = tuple(missing)
        ValueError.__init__(self, f"{PURPOSE[extra]} needs {' and '.join(missing)}, which "
                                  f"{'is' if len(missing) == 1 else 'are'} not installed: install softprop[{extra}] "
                                  f"(pip install 'softprop[{extra}]')")


def _missing(extra: str) -> list[str]:
    if extra not in EXTRAS:
        raise ParameterError("extra", f"must be one of {', '.join(EXTRAS)}, got {extra!r}")
    out = []
    for mod in EXTRAS[extra]:
        try:
            found = importlib.util.find_spec(mod) is not None
        except (ImportError, ValueError):  # a broken or blocked package counts as missing
            found = False
        if not found:
            out.append(mod)
    return out


def available(extra: str) -> bool:
    """Whether every package of ``extra`` can be imported (looked up, not imported)."""
    return not _missing(extra)


def require(extra: str) -> None:
    """Raise :class:`MissingExtraError` (one line, naming ``softprop[extra]``) unless ``extra`` is installed."""
    missing = _missing(extra)
    if missing:
        raise MissingExtraError(extra, missing)
