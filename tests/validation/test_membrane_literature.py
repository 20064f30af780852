"""Membrane mechanics against literature data kept in src/softprop/data (sources in the file headers)."""
from importlib import resources
import numpy as np
import pytest

from softprop.apps.experiments.validation import capsule_shear, load_reference, rbc_stretch


def test_reference_tables_are_present_with_sources():
    for name in ("mills2004_rbc_stretching.csv", "capsule_shear_taylor_deformation.csv"):
        # shipped as package data (an installed wheel has them too), read through importlib.resources
        head = resources.files("softprop.data").joinpath(name).read_text()[:400]
        assert head.startswith("#") and ("Mills" in head or "Pozrikidis" in head)


def test_rbc_stretching_against_mills_2004_quick():
    """162-node RBC, physical parameters through pint: D0 = 7.8 um, shear modulus 5 uN/m, 2e-19 J."""
    mills = load_reference("mills2004_rbc_stretching.csv")
    forces = [87.8, 192.7]
    r = rbc_stretch(forces_pN=forces, subdivisions=2)
    for row in r["rows"]:
        m = mills[np.isclose(mills["force_pN"], row["force_pN"])][0]
        assert row["D_A_um"] == pytest.approx(m["D_A_um"], rel=0.08)
        assert abs(row["volume_change"]) < 0.01
    last = r["rows"][-1]
    # inside the measured min-max bars at 192.7 pN (D_A 12.95-17.65, D_T 3.44-5.09 um)
    assert 12.95 < last["D_A_um"] < 17.65
    assert 3.44 < last["D_T_um"] < 5.09
    assert r["rows"][0]["D_A_um"] < last["D_A_um"]


@pytest.mark.slow
def test_rbc_stretching_full_table():
    mills = load_reference("mills2004_rbc_stretching.csv")
    r = rbc_stretch(forces_pN=tuple(mills["force_pN"]), subdivisions=3)
    for row, m in zip(r["rows"], mills):
        assert row["D_A_um"] == pytest.approx(m["D_A_um"], rel=0.06)


def test_capsule_taylor_deformation_quick():
    """Bead capsule (162 nodes, a = 0.2 b) in simple shear against the boundary-integral band.

    The table's Ca uses the literature's modulus E_s = 3 G_s; the paper's law has G_s = kappa_S
    (docs/membranes.md). Measured (mean of the end and 10% earlier): D = 0.0693 (0.064-0.075; ref 0.08, -13%),
    0.2563 (0.25, +2.5%), 0.5027 (0.50, +0.5%); inclination 38.6, 30.9, 20.8 degrees. The table is a band of about
    +-10%; the coarse mesh is stiffer at small Ca (642 nodes: D = 0.085 there, the slow test)."""
    ref = load_reference("capsule_shear_taylor_deformation.csv")
    # the tolerance per Ca: the measured deviation with a margin
    tolerance = {0.0125: 0.16, 0.05: 0.05, 0.2: 0.03}
    Ds, angles = [], []
    for Ca, rel in tolerance.items():
        r = capsule_shear(Ca, subdivisions=2, strain=12)
        Dref = float(ref["D_approx"][np.isclose(ref["Ca"], Ca)][0])
        D = 0.5 * (r["D"] + r["D_earlier"])  # the coarse mesh tank-treads with a small D oscillation
        Ds.append(D)
        angles.append(r["angle_deg"])
        assert D == pytest.approx(Dref, rel=rel), Ca
        assert 15 < r["angle_deg"] < 45, Ca  # inclined towards the flow (45 degrees in the limit Ca -> 0) ...
    assert angles[0] > angles[1] > angles[2], angles  # ... and less as Ca grows (the capsule aligns with the flow)
    assert Ds[0] < Ds[1] < Ds[2]
    # the small-Ca theory 25/4 Ca holds at the smallest Ca (to the coarse mesh's -11%), not at the larger ones
    assert Ds[0] == pytest.approx(25 / 4 * 0.0125, rel=0.15)
    assert Ds[2] < 0.5 * 25 / 4 * 0.2


@pytest.mark.slow
def test_capsule_taylor_deformation_paper_mesh():
    """642 nodes: measured D = 0.085, 0.166, 0.268, 0.386, 0.512 against 0.08, 0.15, 0.25, 0.37, 0.50."""
    ref = load_reference("capsule_shear_taylor_deformation.csv")
    for Ca, Dref in zip(ref["Ca"], ref["D_approx"]):
        r = capsule_shear(float(Ca), subdivisions=3, strain=12)
        assert r["D"] == pytest.approx(float(Dref), rel=0.15)
