"""The roll multiplier's measurement (benchmarks/roll_multiplier.py; docs/orbit.md "The roll multiplier against the
mesh"): the roll angle read from a mirror-antisymmetric part, its central-difference property, and the docs block
generated from the committed JSON against the orbit search's own multiplier."""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from benchmarks import roll_multiplier as rm
from softprop.apps.orbit import mirror_symmetries


@pytest.fixture(scope="module")
def disc():
    """The RBC rest mesh at 162 nodes facing the flow (axis x), centred off the origin: mirror-symmetric in y and
    z."""
    from softprop.api import resolve

    cfg = resolve("rbc", {"engine": "bim", "preset": "half", "subdivisions": 2})
    particle = cfg.make_particle()
    x = particle.instance(cfg.start_origin(), cfg.start_rotation())
    return np.ascontiguousarray(x + np.array([[3.0], [0.25], [-1.0]]))


def test_the_rest_disc_has_both_mirrors(disc):
    assert sorted(a for a, _ in mirror_symmetries(disc, disc, 9.0)) == [1, 2]


@pytest.mark.parametrize("eps", [1e-5, 1e-3, 3e-2])
def test_a_rigid_roll_is_read_back_from_either_mirror(disc, eps):
    """The antisymmetric part of a rolled symmetric state is the central difference (R_eps x - R_-eps x) / 2:
    the roll angle comes back exactly, and nothing else is in that part."""
    mirrors = dict(mirror_symmetries(disc, disc, 9.0))
    y = rm.rolled(disc, eps)
    for a, perm in mirrors.items():
        theta, rest = rm.roll_angle(y, a, perm)
        assert theta == pytest.approx(eps, rel=1e-9)
        assert rest < 1e-18
        anti = rm.antisymmetric(y, a, perm)
        central = 0.5 * (rm.rolled(disc, eps) - rm.rolled(disc, -eps))
        assert np.abs(anti - central).max() < 1e-11 * max(eps, 1e-3)


def test_a_symmetric_perturbation_reads_no_roll(disc):
    """A deformation symmetric under both mirrors (a stretch along y and z) leaves no antisymmetric part: the
    roll read from the image is the roll of the mode's class alone."""
    mirrors = dict(mirror_symmetries(disc, disc, 9.0))
    c = disc.mean(axis=1, keepdims=True)
    y = c + (disc - c) * np.array([[1.0], [1.01], [0.98]])
    for a, perm in mirrors.items():
        theta, _ = rm.roll_angle(y, a, perm)
        assert abs(theta) < 1e-13


def test_a_tilt_is_not_a_roll(disc):
    """A rotation about z (the disc's tilt in the flow plane) is antisymmetric in y but not in z: its y-mirror part
    has no roll component."""
    mirrors = dict(mirror_symmetries(disc, disc, 9.0))
    c = disc.mean(axis=1, keepdims=True)
    r = disc - c
    e = 1e-3
    y = c + np.stack([math.cos(e) * r[0] - math.sin(e) * r[1], math.sin(e) * r[0] + math.cos(e) * r[1], r[2]])
    theta, rest = rm.roll_angle(y, 1, mirrors[1])
    assert abs(theta) < 1e-14 and rest > 0.99


def test_the_docs_block_is_the_json_and_the_162_node_value_is_the_searchs():
    """The generated block is the committed JSON's, and at 162 nodes from the orbit state the two-period ratio is
    the orbit search's leading multiplier within the search's own error (4e-4, its translation checks)."""
    doc = rm.DOC.read_text()
    m = re.search(rf"<!-- {rm.MARK} -->\n(.*?)\n<!-- /{rm.MARK} -->", doc, re.S)
    assert m, "docs/orbit.md has no roll-multiplier block"
    rows = rm.read()
    assert m.group(1) == rm.block(rows)
    checked = 0
    for r in rows:
        ref = rm.orbit_reference(r)
        if ref is None or r["periods"] < 2:
            continue
        assert abs(r["multiplier"] - ref) < 4e-4, r
        assert r["mirror_spread"] < 1e-8
        checked += 1
    assert checked >= 1
    assert json.loads(rm.JSON.read_text())["rows"]
