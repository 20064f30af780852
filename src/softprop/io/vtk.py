"""Membrane snapshots for ParaView (meshio): one VTU per snapshot and a ``.pvd`` collection of them.

Point data: ``force`` (total internal force per node, (N, 3)), ``displacement`` of each node relative to the
centre of mass from the reference shape (the first snapshot of the run: its shape at t = 0), ``velocity`` if
given; cell data: ``strain_energy_density`` (per undeformed area of each face). Each snapshot carries its own
node positions, so ParaView shows the moving, deforming membrane; the displacement leaves out the advection of
the whole cell (:func:`displacement`), so ParaView's *Warp By Vector* on it shows the deformation (and rotation)
about the centre. ``final.vtu`` (the last state) has the same arrays. Every file is written atomically.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from softprop.io.atomic import atomic_path, safe_mkdir, write_text


def _fields(particle, x):
    x = np.ascontiguousarray(x)
    F = particle.forces(x)
    dens = np.zeros(particle.faces.shape[0])
    for t in particle.terms:
        if t.name == "strain":
            dens = t.energy_density(x)
    return F, dens


def displacement(x, reference) -> np.ndarray:
    """Node displacements (3, N) relative to the centre of mass: ``(x - <x>) - (reference - <reference>)``, the
    centre the mean of the nodes (as the run's centre samples); both arrays (3, N)."""
    x, ref = np.asarray(x, float), np.asarray(reference, float)
    return (x - x.mean(axis=1, keepdims=True)) - (ref - ref.mean(axis=1, keepdims=True))


def write_membrane_vtu(path, particle, x, extra_point_data: dict | None = None, reference=None) -> None:
    """One snapshot as a VTU file (x is (3, N)); with ``reference`` (3, N) its ``displacement``
    (:func:`displacement`)."""
    import meshio

    F, dens = _fields(particle, x)
    pd = {"force": np.ascontiguousarray(F.T)}
    if reference is not None:
        pd["displacement"] = np.ascontiguousarray(displacement(x, reference).T)
    for k, v in (extra_point_data or {}).items():
        pd[k] = np.ascontiguousarray(np.asarray(v).T if np.ndim(v) == 2 else v)
    mesh = meshio.Mesh(np.ascontiguousarray(np.asarray(x).T), [("triangle", particle.faces)], point_data=pd,
                       cell_data={"strain_energy_density": [dens]})
    with atomic_path(path) as tmp:
        mesh.write(str(tmp), file_format="vtu")


def write_membrane_series(path, particle, times, snapshots) -> list[Path]:
    """A ParaView time series: ``<path>`` (.pvd) listing ``<stem>/snap_NNNNN.vtu``, snapshots (S, 3, N); the
    displacements are from the first snapshot (:func:`displacement`).

    Returns the VTU paths written.
    """
    path = Path(path)
    folder = safe_mkdir(path.with_suffix(""))
    snapshots = np.asarray(snapshots)
    written, rows = [], []
    for i, (t, x) in enumerate(zip(times, snapshots)):
        p = folder / f"snap_{i:05d}.vtu"
        write_membrane_vtu(p, particle, x, reference=snapshots[0])
        written.append(p)
        rows.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" '
                    f'file={quoteattr(f"{folder.name}/{p.name}")}/>')
    write_text(path, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
               + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    return written
