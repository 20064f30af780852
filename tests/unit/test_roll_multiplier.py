"""The roll multiplier's measurement (benchmarks/roll_multiplier.py; docs/orbit.md "The roll multiplier against the
mesh"): the roll angle read from a mirror-antisymmetric part, its central-difference property, and the docs block
generated from the committed JSON against the orbit search's own multiplier."""
from __future__ import annotations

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


class _LinearMap:
    """A stand-in period map, linear about the symmetric state x in the roll's class: the roll field r and one
    deformation q of the class (a twist growing along x, antisymmetric under both mirrors, orthogonalised to r),
    coupled non-normally, J r = mu0 r + c q, J q = gamma r + lam q; plus a shift along x per period."""

    def __init__(self, x, mu0, c, gamma, lam, shift):
        from types import SimpleNamespace

        self.x, self.shift = x, shift
        self.M = np.array([[mu0, gamma], [c, lam]])
        r = rm.roll_field(x)
        q = r * (x[0] - x[0].mean())
        q -= (q * r).sum() / (r * r).sum() * r
        self.r, self.q = r / np.linalg.norm(r), q / np.linalg.norm(q)
        self.engine = SimpleNamespace(particle=SimpleNamespace(n_beads=x.shape[1]))
        self.d0, self.computed, self.replayed, self.cache_dir, self.log = 9.0, 0, 0, None, None

    def __call__(self, z, what=""):
        d = z - self.x
        a, b = self.M @ np.array([(d * self.r).sum(), (d * self.q).sum()])
        self.computed += 1
        out = self.x + a * self.r + b * self.q
        out[0] += self.shift * self.computed
        return out


def test_measure_reads_the_rayleigh_quotient_then_the_ratios(disc, tmp_path, monkeypatch):
    """measure()'s bookkeeping on a linear, non-normal map with a known spectrum: theta_1 / eps is the Rayleigh
    quotient mu0 (not the eigenvalue), each later ratio is the power iteration's, and they converge to the
    eigenvalue; the state residual is zero (the map's fixed point, its shift removed)."""
    from softprop.apps import orbit

    mu0, c, gamma, lam = 1.004, 0.03, 0.05, 0.01
    fake = _LinearMap(disc, mu0, c, gamma, lam, shift=0.37)
    monkeypatch.setattr(orbit, "build", lambda model, values: fake)
    np.savez(tmp_path / "checkpoint.npz", x=disc, period=3)
    row = rm.measure("bim_r45_C03_m162", tmp_path, eps=1e-4, periods=4, log=lambda m: None, store=tmp_path)
    assert row["mirrors"]["y"]["theta_over_eps"][0] == pytest.approx(mu0, rel=1e-7)
    v = np.array([math.sin(1e-4) * np.linalg.norm(rm.roll_field(disc)), 0.0])
    thetas = [1e-4]
    for _ in range(4):
        v = fake.M @ v
        thetas.append(math.atan(v[0] / np.linalg.norm(rm.roll_field(disc))))
    ratios = [thetas[i + 1] / thetas[i] for i in range(4)]
    for m in ("y", "z"):
        assert np.allclose(row["mirrors"][m]["ratios"], ratios, rtol=1e-7, atol=0)
    top = max(np.linalg.eigvals(fake.M).real)
    assert abs(ratios[-1] - top) < 1e-3 * abs(ratios[0] - top)
    assert row["multiplier"] == pytest.approx(ratios[-1], rel=1e-7)
    assert row["state_residual_over_d0"] < 1e-12 and max(row["mirror_difference"]) < 1e-9
    assert row["state_period"] == 3 and row["maps_computed"] == 4


def test_measure_refuses_a_state_without_both_mirrors_and_a_bad_case(disc, tmp_path):
    np.savez(tmp_path / "checkpoint.npz", x=disc + 0.01 * np.random.default_rng(1).standard_normal(disc.shape),
             period=1)
    with pytest.raises(SystemExit, match="--state: .*mirror"):
        rm.measure("bim_r45_C03_m162", tmp_path, store=tmp_path)
    with pytest.raises(SystemExit, match="--case: "):
        rm.measure("no_such_case", tmp_path, store=tmp_path)
    with pytest.raises(SystemExit, match="--state: must be a folder"):
        rm.measure("bim_r45_C03_m162", tmp_path / "empty", store=tmp_path)


def test_write_row_keeps_the_computing_runs_walls_for_replayed_periods(tmp_path):
    path = tmp_path / "roll.json"
    base = {"case": "c", "state": "s", "eps": 1e-4, "periods": 2, "nodes": 162}
    rm.write_row({**base, "period_wall_s": [100.0, 200.0], "period_replayed": [False, False]}, path)
    row = rm.write_row({**base, "period_wall_s": [0.01, 0.02], "period_replayed": [True, True]}, path)
    assert row["period_wall_s"] == [100.0, 200.0] and row["wall_s"] == 300.0
    # a rerun that replays the first map and computes the second keeps the first's wall only
    row = rm.write_row({**base, "period_wall_s": [0.01, 250.0], "period_replayed": [True, False]}, path)
    assert row["period_wall_s"] == [100.0, 250.0]
    # another number of periods is another row
    rm.write_row({**base, "periods": 1, "period_wall_s": [90.0], "period_replayed": [False]}, path)
    assert sorted(r["periods"] for r in rm.read(path)) == [1, 2]
