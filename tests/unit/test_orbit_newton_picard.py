"""Newton-Picard shooting of ``softprop orbit`` (``solver = newton_picard``, issue 40; Lust, Roose, Spence &
Champneys 1998, SIAM J. Sci. Comput. 19:1188): Newton on the subspace of the multipliers above ``picard_rho``,
Picard (the plain period) on the rest.

A linear period map with known multipliers (a cluster near 1, one of them unstable, and a complex pair) checks the
subspace against its definition and the contraction against the complement's multipliers; then the orbits of the
minimal model and the ring against the hookstep's, and a budget-stopped search resumes to the same iterate.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from softprop.apps.orbit import Shooting, dominant_subspace, find_orbit, newton_picard

#: the minimal model at T1 = 2 t_R (tests/unit/test_orbit_hookstep.py's SLOW): a transient at 0.667 per period
SLOW = {"T1": 0.0628, "start_periods": 1, "orbit_tol": 1e-11, "integrator": "rk4", "dt": 2e-4}
#: the ring at T1 = 2 t_R (docs/orbit.md: plain periods to 1e-9 d0: 10)
RING = {"T1": 0.377, "integrator": "rk4", "dt": 1e-3, "start_periods": 1, "orbit_tol": 1e-10}

#: the dominant multipliers of the synthetic map: an unstable one, two just inside the circle, the walled study's
#: slow complex pair (|m| 0.96, a 24-period phase) and one at 0.8; the complement's are +-0.2
DOMINANT = (1.02, 0.995, 0.97, complex(0.93, 0.25), 0.8)
REST = 0.2


class LinearMap:
    """A period map with known multipliers: ``P(X) = X* + step e_x + (B + P_T)(X - X*)`` on N nodes, with P_T the
    projection onto the two uniform translations (x, z: the neutral multipliers 1 that the shooting removes) and
    ``B = U C U^T`` on their orthogonal complement (U orthonormal, C block-diagonal: the DOMINANT multipliers,
    2 x 2 rotation-scaling blocks for a complex pair, then +-REST). M = DS DP is B. The attributes the shooting
    reads of a :class:`~softprop.apps.orbit.PeriodMap`: ``d0`` (1), ``log``, the call."""

    def __init__(self, n_nodes=40, seed=0):
        rng = np.random.default_rng(seed)
        n = 3 * n_nodes
        t = np.zeros((2, 3, n_nodes))
        t[0, 0] = t[1, 2] = 1.0 / math.sqrt(n_nodes)
        self.T = t.reshape(2, n).T
        q, _ = np.linalg.qr(np.column_stack([self.T, rng.standard_normal((n, n - 2))]))
        U = q[:, 2:]
        blocks = []
        for m in DOMINANT:
            m = complex(m)
            blocks.append(np.array([[m.real, -m.imag], [m.imag, m.real]]) if m.imag else np.array([[m.real]]))
        k = sum(b.shape[0] for b in blocks)
        self.rest = np.where(np.arange(n - 2 - k) % 2 == 0, REST, -REST)
        C = np.zeros((n - 2, n - 2))
        i = 0
        for b in blocks:
            C[i:i + b.shape[0], i:i + b.shape[0]] = b
            i += b.shape[0]
        C[k:, k:] = np.diag(self.rest)
        self.B = U @ C @ U.T
        self.U_dom, self.U_rest = U[:, :k], U[:, k:]
        self.k = k
        self.x_star = rng.standard_normal((3, n_nodes))
        self.step = 0.3
        self.d0 = 1.0
        self.log = None
        self.calls = 0

    def __call__(self, x, what=""):
        self.calls += 1
        e = np.asarray(x, float).ravel() - self.x_star.ravel()
        y = (self.x_star.ravel() + self.B @ e + self.T @ (self.T.T @ e)).reshape(self.x_star.shape)
        y[0] += self.step
        return y


def test_dominant_subspace_is_the_invariant_subspace_of_the_large_multipliers():
    pm = LinearMap()
    rng = np.random.default_rng(1)
    # a start vector with every dominant mode and the complement (its two multipliers) in it, of equal weights
    u = pm.U_dom @ np.ones(pm.k) + pm.U_rest @ rng.standard_normal(pm.U_rest.shape[1]) / math.sqrt(pm.k)
    sub = dominant_subspace(lambda v: pm.B @ v, None, u, 30, 0.5)
    # the space holds the six dominant multipliers (the pair counts twice) exactly, and the complement's two: the
    # Krylov space of b closes after 6 + 2 products (M's minimal polynomial on it has degree 8)
    assert sub.G.shape == (pm.k, pm.k) and sub.products <= pm.k + 2
    want = np.array(sorted((complex(m) for m in DOMINANT for m in ([m, m.conjugate()] if complex(m).imag else [m])),
                           key=lambda z: (-abs(z), -z.imag)))
    got = np.array(sorted(np.linalg.eigvals(sub.G), key=lambda z: (-abs(z), -z.imag)))
    assert np.allclose(got, want, atol=1e-10)
    # V is orthonormal, W = M V, and V spans an invariant subspace (M V = V G)
    assert np.allclose(sub.V.T @ sub.V, np.eye(pm.k), atol=1e-12)
    assert np.allclose(sub.W, pm.B @ sub.V, atol=1e-12) and np.allclose(sub.W, sub.V @ sub.G, atol=1e-9)


def test_synthetic_map_converges_at_the_complements_rate():
    """With V the exact dominant subspace the step's linear residual is at most M q (q the residual's part
    outside V), so |F| contracts by at least REST (the complement's largest |m|) per step, each step two maps (the
    Picard direction's product and the trial); the subspace costs its products once (the map is linear: its
    model never goes stale). Newton-GMRES on the same map needs a Krylov space per step, its cluster near 1
    included."""
    pm = LinearMap()
    x0 = pm.x_star + 0.05 * np.random.default_rng(2).standard_normal(pm.x_star.shape)
    for _ in range(3):  # start periods: the plain run leaves the slow modes in the residual
        x0 = pm(x0)
    pm.calls = 0
    tol = 1e-10
    sh = Shooting(pm, x0, 1e-6, None)
    x, y, r, hist, steps, ok = newton_picard(sh, x0, tol, 30, 0.5, "none")
    assert ok and hist[-1] <= tol
    # the orbit: X* translated to the pinned centroid, stepping `step` along x
    c = x0.mean(axis=1) - pm.x_star.mean(axis=1)
    assert np.allclose(x.reshape(x0.shape), pm.x_star + c[:, None] * np.array([[1], [0], [1]]), atol=1e-9)
    assert abs(float(y[0].mean() - x0[0].mean()) - pm.step) < 1e-9
    # the predicted count: the residual, one subspace (k + 2 products), and two maps a step for the steps the
    # contraction REST per step needs from the first residual (2-norm, which bounds the largest node's)
    r0 = (sh.shift(pm(x0)) - x0).ravel()
    n_steps = math.ceil(math.log(tol / np.linalg.norm(r0)) / math.log(REST))
    assert steps <= n_steps and sh.used == 1 + (pm.k + 2) + 2 * steps == pm.calls - 1, (steps, n_steps, sh.used)
    # the subspace's Rayleigh-Ritz values are the dominant multipliers (and the first of the complement)
    ritz = sh.subspace
    assert np.allclose(np.sort(np.abs(ritz[:pm.k])), np.sort([abs(complex(m)) for m in DOMINANT
                                                              for _ in range(2 if complex(m).imag else 1)]),
                       atol=1e-10)


def _close(a, b, tol):
    return all(abs(complex(p["real"], p["imag"]) - complex(q["real"], q["imag"])) <= tol for p, q in zip(a, b))


@pytest.mark.parametrize("model, keys, n_mult", [("minimal", SLOW, 6), ("ring", RING, 6)])
def test_newton_picard_finds_the_hookstep_orbit_and_its_multipliers(model, keys, n_mult):
    hook_ = find_orbit(model, {**keys, "solver": "hookstep", "multipliers": n_mult})
    np_ = find_orbit(model, {**keys, "solver": "newton_picard", "multipliers": n_mult})
    assert hook_["converged"] and np_["converged"]
    assert abs(np_["dx_over_d0"] - hook_["dx_over_d0"]) <= 1e-6 * abs(hook_["dx_over_d0"])
    # the same orbit, so the same full multipliers (the tilt the symmetric search leaves out included)
    assert len(np_["multipliers"]) == n_mult and _close(np_["multipliers"], hook_["multipliers"], 1e-6)
    assert np_["stable"] == hook_["stable"]
    # the subspace's Rayleigh-Ritz values (the symmetric class) are multipliers of the full map: each one above
    # picard_rho is one of the full list (the subspace was built before the last steps: to 1e-4)
    full = np.array([complex(q["real"], q["imag"]) for q in np_["multipliers"]])
    for q in np_["subspace_multipliers"]:
        if q["abs"] > 0.5:
            assert np.abs(full - complex(q["real"], q["imag"])).min() < 1e-4, (q, full)
    assert hook_["subspace_multipliers"] is None


def test_minimal_symmetric_slow_mode_is_the_subspace():
    """At T1 = 2 t_R the plain run from the symmetric start decays at 0.667 per period: the symmetric class's one
    multiplier above 1/2, which the subspace finds (and Newton removes, 4 steps like the hookstep's)."""
    o = find_orbit("minimal", {**SLOW, "solver": "newton_picard", "multipliers": 0})
    assert o["converged"] and o["newton_steps"] <= 5
    big = [q for q in o["subspace_multipliers"] if q["abs"] > 0.5]
    assert len(big) == 1 and abs(big[0]["real"] - 0.6668) < 1e-3 and big[0]["imag"] == 0.0


def test_newton_picard_search_resumes_to_the_same_iterate(tmp_path):
    keys = {**SLOW, "start_periods": 0, "solver": "newton_picard", "multipliers": 0}
    whole = find_orbit("minimal", keys, out=tmp_path / "whole")
    assert whole["converged"]
    part = tmp_path / "part"
    cap = whole["period_maps"] // 2
    first = find_orbit("minimal", {**keys, "max_maps": cap}, out=part)
    assert not first["converged"] and first["period_maps"] == cap
    n = len(first["residual_history"])
    assert first["residual_history"] == whole["residual_history"][:n]
    # the rest: the maps before the stop replayed by key, the same iterates bit for bit
    done = find_orbit("minimal", keys, out=part)
    assert done["maps_replayed"] >= cap and done["maps_replayed"] + done["maps_computed"] == whole["period_maps"]
    assert done["converged"] and done["dx"] == whole["dx"] and done["residual_history"] == whole["residual_history"]
