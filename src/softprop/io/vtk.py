"""Membrane snapshots for ParaView (meshio): VTU files and an XDMF time series.

Point data: ``force`` (total internal force per node, (N, 3)), ``velocity`` if given; cell data:
``strain_energy_density`` (per undeformed area of each face).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _fields(particle, x):
    F = particle.forces(np.ascontiguousarray(x))
    dens = np.zeros(particle.faces.shape[0])
    for t in particle.terms:
        if t.name == "strain":
            dens = t.energy_density(np.ascontiguousarray(x))
    return F, dens


def write_membrane_vtu(path, particle, x, extra_point_data: dict | None = None) -> None:
    """One snapshot as a VTU file (x is (3, N))."""
    import meshio

    F, dens = _fields(particle, x)
    pd = {"force": np.ascontiguousarray(F.T)}
    for k, v in (extra_point_data or {}).items():
        pd[k] = np.ascontiguousarray(np.asarray(v).T if np.ndim(v) == 2 else v)
    mesh = meshio.Mesh(np.ascontiguousarray(x.T), [("triangle", particle.faces)], point_data=pd,
                       cell_data={"strain_energy_density": [dens]})
    mesh.write(str(path))


def write_membrane_series(path, particle, times, snapshots) -> None:
    """An XDMF (+HDF5) time series of membrane snapshots, snapshots (S, 3, N)."""
    import meshio

    import contextlib

    path = Path(path).resolve()
    # meshio writes the heavy-data .h5 file into the working directory: write from the target directory
    with contextlib.chdir(path.parent), meshio.xdmf.TimeSeriesWriter(path.name) as w:
        w.write_points_cells(np.ascontiguousarray(snapshots[0].T), [("triangle", particle.faces)])
        for t, x in zip(times, snapshots):
            F, dens = _fields(particle, x)
            # the mesh topology is fixed; the moving node positions go in as point data
            w.write_data(float(t), point_data={"position": np.ascontiguousarray(x.T),
                                               "displacement": np.ascontiguousarray((x - snapshots[0]).T),
                                               "force": np.ascontiguousarray(F.T)},
                         cell_data={"strain_energy_density": [dens]})
