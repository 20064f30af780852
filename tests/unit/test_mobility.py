"""Mobility tensors: hand-computed two-bead values, symmetry, positive definiteness, kernels = dense."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from softprop.hydro.mobility import MOBILITIES, Mobility, apply_numpy, mobility_matrix

ETA, A = 1.3, 0.2
ZETA = 6 * math.pi * ETA * A


def two_beads(d):
    return np.ascontiguousarray(np.array([[0.0, d], [0.0, 0.0], [0.0, 0.0]]))


def block12(kind, d):
    return mobility_matrix(two_beads(d), ETA, A, kind)[0:3, 3:6]


def test_self_mobility_is_stokes():
    for kind in MOBILITIES:
        H = mobility_matrix(two_beads(5.0), ETA, A, kind)
        assert np.allclose(H[:3, :3], np.eye(3) / ZETA)


def test_oseen_two_beads_hand_values():
    d = 1.7
    B = block12("oseen", d)
    assert B[0, 0] == pytest.approx(2 / (8 * math.pi * ETA * d))
    assert B[1, 1] == pytest.approx(1 / (8 * math.pi * ETA * d))
    assert B[2, 2] == pytest.approx(1 / (8 * math.pi * ETA * d))
    assert abs(B[0, 1]) < 1e-15


def test_rpy_two_beads_hand_values():
    d = 1.0  # > 2a
    B = block12("rpy", d)
    assert B[0, 0] == pytest.approx((1 - 2 * A**2 / (3 * d**2)) / (4 * math.pi * ETA * d))
    assert B[1, 1] == pytest.approx((1 + 2 * A**2 / (3 * d**2)) / (8 * math.pi * ETA * d))
    # overlapping beads, r = a: (1 - 9/32 + 3/32)/zeta along the line, (1 - 9/32)/zeta across
    B = block12("rpy", A)
    assert B[0, 0] == pytest.approx((26 / 32) / ZETA)
    assert B[1, 1] == pytest.approx((23 / 32) / ZETA)


def test_rpy_continuous_at_contact():
    lo = block12("rpy", 2 * A * (1 - 1e-10))
    hi = block12("rpy", 2 * A * (1 + 1e-10))
    assert np.abs(lo - hi).max() < 1e-8 / ZETA


def test_rpy_far_field_tends_to_oseen():
    d = 1e3
    assert np.abs(block12("rpy", d) - block12("oseen", d)).max() < 1e-6 * np.abs(block12("oseen", d)).max()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 30), spread=st.floats(0.05, 3.0))
def test_rpy_symmetric_positive_definite(seed, n, spread):
    r = np.random.default_rng(seed)
    # clustered positions: many pairs overlap (r < 2a) when spread is small
    x = np.ascontiguousarray(spread * r.normal(size=(3, n)))
    H = mobility_matrix(x, ETA, A, "rpy")
    assert np.allclose(H, H.T, atol=1e-14 / ZETA)
    assert np.linalg.eigvalsh(H).min() > 0


def test_rpy_spd_includes_overlapping_pairs(rng):
    x = np.ascontiguousarray(0.1 * rng.normal(size=(3, 40)))
    d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=0)
    assert (d[np.triu_indices(40, 1)] < 2 * A).mean() > 0.5
    assert np.linalg.eigvalsh(mobility_matrix(x, ETA, A, "rpy")).min() > 0


@pytest.mark.parametrize("kind", sorted(MOBILITIES))
def test_matrix_free_kernels_equal_dense(kind, rng):
    x = np.ascontiguousarray(rng.normal(size=(3, 57)))
    F = np.ascontiguousarray(rng.normal(size=(3, 57)))
    out = np.zeros_like(x)
    Mobility(kind, ETA, A).apply(x, F, out)
    ref = (mobility_matrix(x, ETA, A, kind) @ F.T.reshape(-1)).reshape(-1, 3).T
    assert np.abs(out - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(apply_numpy(x, F, ETA, A, kind) - ref).max() < 1e-12 * np.abs(ref).max()


def test_bad_mobility_parameters():
    from softprop.errors import ParameterError

    with pytest.raises(ParameterError, match="mobility"):
        Mobility("stokeslet", 1, 1)
    with pytest.raises(ParameterError, match="a: must be in"):
        Mobility("rpy", 1, 0)
