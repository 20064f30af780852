"""Immersed-boundary kernels: partition of unity, first moment, exact interpolation of linear fields,
force conservation in spreading, interpolation/spreading adjointness."""
import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.lbm.ibm import KERNELS, ImmersedBoundary, phi


@pytest.mark.parametrize("kernel", sorted(KERNELS))
def test_kernel_moments(kernel):
    for shift in np.linspace(0, 1, 11):
        r = np.arange(-4, 5) + shift
        w = phi(kernel, r)
        assert w.sum() == pytest.approx(1.0, abs=1e-12)
        assert (w * r).sum() == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("kernel", sorted(KERNELS))
def test_interpolation_and_spreading(kernel, rng):
    Sx, ny, Sz = 16, 20, 12
    ib = ImmersedBoundary(ny, kernel)
    y = np.arange(ny) - 0.5 * (ny - 1)
    u = np.zeros((Sx, ny, Sz, 3))
    u[..., 0] = 0.3 + 0.01 * y[None, :, None]  # linear in y: interpolated exactly away from walls
    X = np.ascontiguousarray(np.vstack([rng.uniform(0, Sx, 50), rng.uniform(-5, 5, 50), rng.uniform(0, Sz, 50)]))
    U = ib.interpolate(u, X)
    assert np.allclose(U[0], 0.3 + 0.01 * X[1], atol=1e-12)
    assert np.allclose(U[1:], 0.0)
    F = np.ascontiguousarray(rng.normal(size=(3, 50)))
    field = np.zeros((Sx, ny, Sz, 3))
    ib.spread(F, X, field)
    assert np.allclose(field.sum(axis=(0, 1, 2)), F.sum(axis=1), rtol=1e-12, atol=1e-12)
    # adjointness: sum_nodes F . I[u] = sum_lattice S[F] . u for any u
    v = rng.normal(size=(Sx, ny, Sz, 3))
    assert (F * ib.interpolate(v, X)).sum() == pytest.approx((field * v).sum(), rel=1e-10)


def test_periodic_wrap_and_wall_clipping():
    ib = ImmersedBoundary(10, "peskin4")
    field = np.zeros((8, 10, 8, 3))
    X = np.ascontiguousarray(np.array([[0.2], [0.0], [7.9]]))
    ib.spread(np.ascontiguousarray(np.array([[1.0], [0.0], [0.0]])), X, field)
    assert field[..., 0].sum() == pytest.approx(1.0)
    assert field[7, :, :, 0].sum() > 0 and field[:, :, 0, 0].sum() > 0  # wrapped around x and z
    near_wall = np.ascontiguousarray(np.array([[4.0], [4.4], [4.0]]))
    f2 = np.zeros_like(field)
    ib.spread(np.ascontiguousarray(np.array([[1.0], [0.0], [0.0]])), near_wall, f2)
    assert f2[..., 0].sum() < 1.0  # weights beyond the wall are dropped
    with pytest.raises(ParameterError, match="kernel"):
        ImmersedBoundary(10, "gauss")


def test_clear_undoes_a_spread_exactly():
    """The lattice engine clears the supports of the last step's nodes instead of the whole force field."""
    ib = ImmersedBoundary(10)
    rng = np.random.default_rng(4)
    X = np.vstack([rng.uniform(0, 12, 30), rng.uniform(-4.8, 4.8, 30), rng.uniform(0, 8, 30)])
    field = np.zeros((12, 10, 8, 3))
    ib.spread(rng.normal(size=(3, 30)), X, field)
    assert np.count_nonzero(field) > 0
    ib.clear(X, field)
    assert not field.any()


@pytest.mark.parametrize("kernel", sorted(KERNELS))
def test_support_weights_are_the_kernel_function(kernel, rng):
    """The closed-form support weights (one square root per axis) equal phi at every support point, and a
    precomputed support gives the same spreading and interpolation as the positions."""
    ib = ImmersedBoundary(10, kernel)
    X = np.vstack([rng.uniform(-30, 30, 200), rng.uniform(-4.5, 4.5, 200), rng.uniform(-30, 30, 200)])
    X[:, :3] = [[0.0, 1.5, 2.0], [0.0, 0.5, -1.0], [3.0, 3.5, 4.0]]  # integer and half-integer positions
    shape = (12, 10, 8, 3)
    sup = ib.support(X, shape)
    for d, (offset, box) in enumerate(((0.0, shape[0]), (ib.y0, None), (0.0, shape[2]))):
        for m in range(ib.width):
            r = X[d] + offset - (sup.start[d] + m)
            if box is not None:  # x and z start indices are wrapped into the box: the nearest image
                r -= box * np.round(r / box)
            assert np.allclose(sup.weights[d, m], phi(kernel, r), atol=1e-14)
    assert np.allclose(sup.weights.sum(axis=1), 1.0, atol=1e-14)
    F = rng.normal(size=X.shape)
    a, b = np.zeros(shape), np.zeros(shape)
    ib.spread(F, X, a)
    ib.spread(F, X, b, support=sup)
    assert np.array_equal(a, b)
    u = rng.normal(size=shape)
    assert np.array_equal(ib.interpolate(u, X), ib.interpolate(u, X, support=sup))
    with pytest.raises(ValueError, match="support"):
        ib.spread(F, X, np.zeros((8, 10, 8, 3)), support=sup)
