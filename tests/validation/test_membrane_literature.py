"""Membrane mechanics against literature data kept in tests/data (sources in the file headers)."""
import numpy as np
import pytest

from softprop.experiments.validation import capsule_shear, load_reference, rbc_stretch


def test_reference_tables_are_present_with_sources():
    for name in ("mills2004_rbc_stretching.csv", "capsule_shear_taylor_deformation.csv"):
        head = open(load_reference.__globals__["DATA"] / name).read(400)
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
    """Bead capsule (162 nodes, a = 0.2 b) in simple shear: D grows with Ca but stays below the
    boundary-integral band; the bead model under-deforms (docs/membranes.md)."""
    ref = load_reference("capsule_shear_taylor_deformation.csv")
    Ds = []
    for Ca in (0.0125, 0.05, 0.2):
        r = capsule_shear(Ca, subdivisions=2, strain=12)
        Ds.append(r["D"])
        Dref = float(ref["D_approx"][np.isclose(ref["Ca"], Ca)][0])
        assert 0.2 * Dref < r["D"] < 1.1 * Dref
        assert 0 < r["angle_deg"] < 50  # inclined towards the flow direction, below 45 deg as Ca grows
    assert Ds[0] < Ds[1] < Ds[2]


@pytest.mark.slow
def test_capsule_taylor_deformation_paper_mesh():
    ref = load_reference("capsule_shear_taylor_deformation.csv")
    for Ca, Dref in zip(ref["Ca"], ref["D_approx"]):
        r = capsule_shear(float(Ca), subdivisions=3, a=0.5, strain=12)
        assert 0.5 * Dref < r["D"] < 1.15 * Dref
