"""Red blood cell: biconcave mesh (Evans-Fung), Skalak strain, Helfrich bending (Meyer's force or Jülicher's
variational energy), volume conservation."""
from __future__ import annotations

from softprop.errors import ParameterError
from softprop.models.mechanics.membrane import InPlaneStrain, JuelicherBending, MeyerBending, VolumeConservation
from softprop.models.particles.base import ParticleType
from softprop.models.particles.mesh import MeshTopology, biconcave, icosphere, volume

#: Evans & Fung (1972) shape coefficients quoted in the supplement
RBC_SHAPE = dict(C0=0.207, C2=2.003, C4=-1.123)
#: the discretisations of the Helfrich bending energy 2 kB int H^2 dA (``bending``); the first is the default
BENDINGS = ("meyer", "juelicher", "juelicher_mixed")


def red_blood_cell(r0: float = 9.0, a: float = 0.5, kS: float = 6.51879e-4, kalpha: float = 6.51879e-2,
                   kB: float = 2.08293e-4, kV: float = 6.51879e-2, subdivisions: int = 3,
                   bending: str = "meyer") -> ParticleType:
    """RBC particle type with its symmetry axis along x (the flow direction); large diameter d0 = 2 r0.

    Defaults are the paper's lattice values (r0 = 9). kS is the strain modulus of the paper's Skalak form
    (small-strain shear modulus kS/3), kalpha its area-dilation modulus, kB the bending modulus of
    E_B = 2 kB int H^2 dS, kV the volume modulus. ``bending``: "meyer" (Meyer et al.'s force, not an exact
    gradient; the paper's), "juelicher" (Jülicher's edge-based energy with barycentric vertex areas, and its exact
    gradient) or "juelicher_mixed" (the same with Meyer's mixed Voronoi areas), all with the same kB
    (docs/membranes.md).
    """
    if bending not in BENDINGS:
        raise ParameterError("bending", f"must be one of {', '.join(BENDINGS)}, got {bending!r}")
    v, f = icosphere(subdivisions)
    x = biconcave(v, r0, **RBC_SHAPE)
    top = MeshTopology(f, x.shape[1])  # validates closed, oriented, manifold
    V0 = volume(x, f)
    if bending == "meyer":
        bend = MeyerBending(f, kB)
    else:
        bend = JuelicherBending(f, top.dihedral, kB, area="mixed" if bending == "juelicher_mixed" else "barycentric")
    terms = [InPlaneStrain(f, x, "skalak", kS, kalpha), bend, VolumeConservation(f, kV, V0)]
    return ParticleType("rbc", x, terms, radius=a, r0=r0, stiffness=kS,
                        params=dict(r0=r0, a=a, kS=kS, kalpha=kalpha, kB=kB, kV=kV, subdivisions=subdivisions,
                                    V0=V0, bending=bending), relaxation="membrane", faces=f)
