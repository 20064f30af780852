"""Every energy term: force = -grad E (central differences), zero net force and torque."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from softprop.models.mechanics import TERMS, HarmonicBonds, LogCosBending, MeyerBending
from softprop.models.particles import minimal_model, ring_polymer
from tests.conftest import central_gradient


def _terms_and_configs(rng):
    ring = ring_polymer(a=0.1, r0=3.0, k=10.0, kappa=50.0, N=10)
    mm = minimal_model(a=0.1, b=2.0, k=60.0)
    out = []
    for p in (ring, mm):
        for _ in range(3):
            x = p.instance() + 0.3 * rng.normal(size=p.reference.shape)
            for t in p.terms:
                out.append((t, np.ascontiguousarray(x)))
    from tests.unit.test_membranes import _deformed, membrane_terms

    X, x, f = _deformed(1)
    out += [(t, x) for t in membrane_terms(X, f)]
    out.append((MeyerBending(f, 0.1), x))
    from softprop.models.mechanics.membrane import JuelicherBending
    from softprop.models.particles.mesh import MeshTopology

    out.append((JuelicherBending(f, MeshTopology(f, x.shape[1]).dihedral, 0.1), x))
    out.append((JuelicherBending(f, MeshTopology(f, x.shape[1]).dihedral, 0.1, area="mixed"), x))
    return out


def test_registry_covers_all_terms_used(rng):
    used = {type(t).name for t, _ in _terms_and_configs(rng)}
    assert used == set(TERMS)


def test_force_is_minus_gradient(rng):
    for term, x in _terms_and_configs(rng):
        if not term.exact_gradient:
            continue  # Meyer's force: compared with the Helfrich gradient in test_membranes
        F = term.forces(x)
        G = central_gradient(term.energy, x)
        scale = np.abs(G).max()
        assert np.abs(F - G).max() < 1e-6 * max(1.0, scale), term.name


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kappa=st.floats(0.1, 100.0), k=st.floats(0.1, 100.0))
def test_ring_forces_match_gradient_random(seed, kappa, k):
    r = np.random.default_rng(seed)
    p = ring_polymer(a=0.1, r0=2.0, k=k, kappa=kappa, N=7)
    x = np.ascontiguousarray(p.instance() + 0.2 * r.normal(size=(3, 7)))
    F = p.forces(x)
    G = central_gradient(p.energy, x, h=1e-6)
    assert np.abs(F - G).max() <= 1e-5 * max(1.0, np.abs(G).max())


def test_net_force_and_torque_vanish(rng):
    for term, x in _terms_and_configs(rng):
        F = term.forces(x)
        assert np.abs(F.sum(axis=1)).max() < 1e-10 * max(1.0, np.abs(F).max())
        torque = np.cross(x.T, F.T).sum(axis=0)
        assert np.abs(torque).max() < 1e-9 * max(1.0, np.abs(F).max() * np.abs(x).max())


def test_spring_hand_value():
    x = np.ascontiguousarray(np.array([[0.0, 3.0], [0.0, 0.0], [0.0, 0.0]]))
    t = HarmonicBonds([(0, 1)], k=2.0, rest_length=1.0)
    assert t.energy(x) == pytest.approx(0.5 * 2.0 * 4.0)
    F = t.forces(x)
    assert F[0, 0] == pytest.approx(4.0) and F[0, 1] == pytest.approx(-4.0)


def test_bending_straight_triple_is_minimum():
    t = LogCosBending([(0, 1, 2)], kappa=1.0)
    straight = np.ascontiguousarray(np.array([[-1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    bent = straight.copy()
    bent[1, 1] = 0.2
    assert t.energy(straight) == pytest.approx(-0.5 * np.log(2.0))
    assert t.energy(bent) > t.energy(straight)
    assert np.abs(t.forces(straight)).max() < 1e-12


def test_undeformed_minimal_model_is_force_free():
    p = minimal_model(a=0.1, b=2.0, k=60.0)
    assert np.abs(p.forces(p.instance())).max() < 1e-12
    assert p.energy(p.instance()) == pytest.approx(0.0)


def _attributes(term) -> dict:
    return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(term).items()}


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def test_terms_are_pure_functions_of_positions(rng):
    """Evaluating a term leaves nothing on it: energy, forces (and the strain density) are functions of x only,
    so two evaluations in any order give the same numbers."""
    for term, x in _terms_and_configs(rng):
        before = _attributes(term)
        y = np.ascontiguousarray(x + 0.05 * rng.normal(size=x.shape))
        e_x = term.energy(x)
        F_y = term.forces(y)
        if hasattr(term, "energy_density"):
            dens_y = term.energy_density(y)
            assert np.array_equal(term.energy_density(y), dens_y)
        after = _attributes(term)
        assert set(before) == set(after) and all(_same(before[k], after[k]) for k in before), term.name
        assert term.energy(x) == e_x and np.array_equal(term.forces(y), F_y)
