import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def central_gradient(energy, x, h=1e-6):
    """-dE/dx by central differences, (3, N)."""
    g = np.zeros_like(x)
    for d in range(x.shape[0]):
        for i in range(x.shape[1]):
            xp = x.copy()
            xm = x.copy()
            xp[d, i] += h
            xm[d, i] -= h
            g[d, i] = -(energy(xp) - energy(xm)) / (2 * h)
    return g
