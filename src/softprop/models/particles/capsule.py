"""Elastic capsule: icosphere mesh, Neo-Hookean strain, dihedral bending, volume conservation."""
from __future__ import annotations

from softprop.models.mechanics.membrane import DihedralBending, InPlaneStrain, VolumeConservation
from softprop.models.particles.base import ParticleType
from softprop.models.particles.mesh import MeshTopology, icosphere, mean_edge_length, volume


def edge_for_radius(r0: float, subdivisions: int) -> float:
    """Mean edge length b that puts the nodes of an icosphere of this level on a sphere of radius r0."""
    v, f = icosphere(subdivisions)
    return r0 * mean_edge_length(v, f)


#: the icosphere level of the paper's capsule (642 nodes): the mesh on which the default edge b = 1 sets its size
PAPER_SUBDIVISIONS = 3


def paper_radius() -> float:
    """r0 of the paper's capsule (3 subdivisions, b = 1): 6.6344."""
    v, f = icosphere(PAPER_SUBDIVISIONS)
    return 1.0 / mean_edge_length(v, f)


def mesh_radius(r0: float | None, b_is_default: bool, subdivisions: int) -> float | None:
    """The radius a capsule's mesh is scaled to: ``r0`` when given; else, on a mesh other than the paper's with the
    default edge, the paper's radius (:func:`paper_radius`), so that changing ``subdivisions`` refines the same
    cell instead of making a smaller or larger one (issue 37: ``subdivisions = 1`` with b = 1 was a cell of d0 =
    3.4); None where the edge b sets the size (the paper's mesh, or an edge given: the quick presets' rescaled b).
    """
    if r0 is not None:
        return float(r0)
    if b_is_default and int(subdivisions) != PAPER_SUBDIVISIONS:
        return paper_radius()
    return None


def capsule(a: float = 0.2, b: float = 1.0, kS: float = 0.2, kB: float = 0.1, kV: float = 3.0,
            subdivisions: int = 3) -> ParticleType:
    """Capsule particle type.

    The icosphere (subdivisions = 3: 642 nodes, 1280 faces) is scaled so that the mean edge length is b;
    r0 is the radius of the sphere carrying the nodes (b = 1 gives r0 = 6.634, the paper's 6.63). The
    reference volume V0 is the volume of that mesh (so that the rest shape is force-free in E_V).

    Parameters
    ----------
    a : bead radius (length); b : mean edge length (length); kS : Neo-Hookean shear modulus (energy/area);
    kB : bending rigidity (energy); kV : volume modulus (energy/volume); subdivisions : icosphere level.
    """
    v, f = icosphere(subdivisions)
    r0 = b / mean_edge_length(v, f)
    x = v * r0
    top = MeshTopology(f, x.shape[1])
    V0 = volume(x, f)
    terms = [InPlaneStrain(f, x, "neo_hookean", kS), DihedralBending(top.dihedral, kB), VolumeConservation(f, kV, V0)]
    return ParticleType("capsule", x, terms, radius=a, r0=r0, stiffness=kS,
                        params=dict(a=a, b=b, kS=kS, kB=kB, kV=kV, subdivisions=subdivisions, V0=V0),
                        relaxation="membrane", faces=f)
