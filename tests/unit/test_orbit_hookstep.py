"""The globalised Newton of ``softprop orbit`` (``solver = hookstep``, issue 40): the trust-region hookstep on the
GMRES Krylov subspace (Viswanath 2007, J. Fluid Mech. 580:339; 2009, Phil. Trans. R. Soc. A 367:561).

The pieces against their definitions (Arnoldi's relation, the constrained least-squares minimum and its optimality
conditions), then the search: the same orbit as the line-search Newton, from a full step or from a region far
smaller than the Newton step (the radius has to grow), and a budget-stopped search resumes to the same iterate.
"""
from __future__ import annotations

import numpy as np
import pytest

from softprop.apps.orbit import arnoldi, find_orbit, hook

#: the minimal model at T1 = 2 t_R: a start transient decaying at 0.667 per period and an unstable tilt (1.0137),
#: where Newton needs several nonlinear steps (docs/orbit.md); rk4 at 10x the default Euler step, for speed
SLOW = {"T1": 0.0628, "start_periods": 1, "multipliers": 0, "orbit_tol": 1e-11, "integrator": "rk4", "dt": 2e-4}


def _random_system(seed, n=12):
    rng = np.random.default_rng(seed)
    # a period map's M - I: most modes contract fast (M ~ 0, so -I), a few slow ones near the unit circle
    m = np.diag(np.r_[[0.98, 0.95, -0.5], rng.uniform(-0.1, 0.1, n - 3)])
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return q @ m @ q.T - np.eye(n), rng.standard_normal(n)


def test_arnoldi_relation_and_the_full_space_solve():
    a, b = _random_system(1)
    V, H, beta, k = arnoldi(lambda v: a @ v, b, b.size, 1e-14)
    # the whole space: k = n, the last basis vector zero (the breakdown: A maps the space into itself)
    assert k == b.size and np.allclose(V[:, :k].T @ V[:, :k], np.eye(k), atol=1e-12) and not V[:, k].any()
    assert np.allclose(a @ V[:, :k], V @ H, atol=1e-12)
    Vs, Hs, _, ks = arnoldi(lambda v: a @ v, b, 5, 1e-14)
    assert ks == 5 and np.allclose(Vs.T @ Vs, np.eye(6), atol=1e-12) and np.allclose(a @ Vs[:, :5], Vs @ Hs)
    e1 = np.zeros(k + 1)
    e1[0] = beta
    y = np.linalg.lstsq(H, e1, rcond=None)[0]
    assert np.allclose(V[:, :k] @ y, np.linalg.solve(a, b), rtol=1e-9, atol=1e-12)
    # GMRES's stopping test: a loose tolerance stops early with the least-squares residual below it
    V, H, beta, k = arnoldi(lambda v: a @ v, b, b.size, 0.1)
    e1 = np.zeros(k + 1)
    e1[0] = beta
    assert k < b.size and np.linalg.norm(e1 - H @ np.linalg.lstsq(H, e1, rcond=None)[0]) <= 0.1 * beta


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_hookstep_is_the_constrained_least_squares_minimum(seed):
    a, b = _random_system(seed)
    V, H, beta, k = arnoldi(lambda v: a @ v, b, 8, 1e-14)
    e1 = np.zeros(k + 1)
    e1[0] = beta

    def model(y):
        return float(np.sum((e1 - H @ y) ** 2))

    y_newton, mu0 = hook(H, beta, np.inf)
    assert mu0 == 0.0 and np.allclose(y_newton, np.linalg.lstsq(H, e1, rcond=None)[0], rtol=1e-10)
    rng = np.random.default_rng(seed)
    for frac in (0.7, 0.3, 0.05):
        delta = frac * np.linalg.norm(y_newton)
        y, mu = hook(H, beta, delta)
        # on the region's edge, with the multiplier mu > 0 of the optimality condition (H^T H + mu I) y = H^T b
        assert mu > 0 and abs(np.linalg.norm(y) - delta) <= 1e-10 * delta
        assert np.allclose((H.T @ H + mu * np.eye(k)) @ y, H.T @ e1, rtol=1e-8, atol=1e-10 * beta)
        # no point of the region does better (random points on and inside the sphere, and the scaled Newton step)
        trials = rng.standard_normal((200, k))
        trials *= delta * rng.uniform(0.0, 1.0, (200, 1)) ** (1 / k) / np.linalg.norm(trials, axis=1)[:, None]
        best = min(model(t) for t in [*trials, y_newton * delta / np.linalg.norm(y_newton)])
        assert model(y) <= best * (1 + 1e-12)
    # the Newton step inside the region is taken whole
    y, mu = hook(H, beta, 2 * np.linalg.norm(y_newton))
    assert mu == 0.0 and np.allclose(y, y_newton)
    # a general right-hand side (the model of a reused space at a new point, c = -V^T F): the same conditions
    c = rng.standard_normal(k + 1)
    delta = 0.2 * np.linalg.norm(np.linalg.lstsq(H, c, rcond=None)[0])
    y, mu = hook(H, c, delta)
    assert mu > 0 and abs(np.linalg.norm(y) - delta) <= 1e-10 * delta
    assert np.allclose((H.T @ H + mu * np.eye(k)) @ y, H.T @ c, rtol=1e-8, atol=1e-10 * np.linalg.norm(c))


def test_hookstep_finds_the_line_search_orbit():
    line = find_orbit("minimal", {**SLOW, "solver": "newton"})
    hook_ = find_orbit("minimal", {**SLOW, "solver": "hookstep"})
    assert line["converged"] and hook_["converged"]
    assert abs(hook_["dx_over_d0"] - line["dx_over_d0"]) <= 1e-8 * abs(line["dx_over_d0"])
    # the same Newton steps (the full step is accepted each time: residuals 1.9e-2, 2.8e-3, 3.3e-5, 5.7e-9, 7e-15
    # d0), without GMRES's closing product per step: 13 maps against 17
    assert hook_["newton_steps"] == line["newton_steps"] and hook_["period_maps"] < line["period_maps"]
    # a first region far inside the Newton step (RMS 1e-3 d0 against a residual of 1.9e-2 d0): the radius has to
    # double its way out (each accepted edge step with rho > 0.75), to the same orbit; the steps cut by the region
    # are taken in the Krylov space of the step before (one map each): 8 steps in 17 maps (25 with a new space
    # for every step)
    small = find_orbit("minimal", {**SLOW, "solver": "hookstep", "trust_radius": 1e-3})
    assert small["converged"] and small["newton_steps"] > hook_["newton_steps"]
    assert small["period_maps"] <= 20
    assert abs(small["dx_over_d0"] - line["dx_over_d0"]) <= 1e-8 * abs(line["dx_over_d0"])


def test_hookstep_search_resumes_to_the_same_iterate(tmp_path):
    keys = {**SLOW, "start_periods": 0, "solver": "hookstep", "trust_radius": 1e-3}
    whole = find_orbit("minimal", keys, out=tmp_path / "whole")
    part = tmp_path / "part"
    # stopped after 12 of its 18 maps (9 steps, from the second on in the Krylov space of the one before while
    # the region cuts them): the iterates before the stop are the whole search's, bit for bit
    first = find_orbit("minimal", {**keys, "max_maps": 12}, out=part)
    assert not first["converged"] and first["period_maps"] == 12 and 2 < first["newton_steps"] < whole["newton_steps"]
    n = len(first["residual_history"]) - 1
    assert first["residual_history"][:n] == whole["residual_history"][:n]
    done = find_orbit("minimal", keys, out=part)
    assert done["maps_replayed"] >= 11 and done["maps_replayed"] + done["maps_computed"] == whole["period_maps"]
    assert done["converged"] and done["dx"] == whole["dx"] and done["residual_history"] == whole["residual_history"]


#: the cheapest slit case: preset half's groups at r0 = 2.25 (32 x 12 x 32), the 42-node mesh, A = 1
SLIT_A1 = {"engine": "slit", "preset": "half", "C1": 0.03, "r0": 2.25, "subdivisions": 1, "A": 1.0}


def test_slit_map_keeps_the_mirrors_of_the_channel():
    """The slit's period map commutes with y -> -y (the walls' mid-plane) and z -> -z (the slit is uniform in z):
    a cell started on the mid-plane is mapped to a cell with both mirrors (to 1e-9 d0; measured 4e-14), the
    symmetric class the hookstep searches. Started off the mid-plane (y0 = 0.5 dx) the y mirror is gone."""
    from softprop.apps.orbit import build, mirror_symmetries

    pm = build("rbc", SLIT_A1)
    x = pm.engine.initial_positions()
    y = pm(x)
    found = mirror_symmetries(x, y, pm.d0)
    assert [a for a, _ in found] == [1, 2]
    for a, perm in found:  # the permutation maps the mirrored image onto itself node by node
        m = y[:, perm].copy()
        m[a] = 2 * x[a].mean() - m[a]
        assert np.abs(m - y).max() < 1e-9 * pm.d0 and sorted(perm.tolist()) == list(range(x.shape[1]))
    off = build("rbc", {**SLIT_A1, "y0": 0.5})
    xo = off.engine.initial_positions()
    assert [a for a, _ in mirror_symmetries(xo, off(xo), off.d0)] == [2]


def test_cost_table_of_the_docs_is_generated_from_the_benchmark_json():
    """docs/orbit.md's "Cost" table is benchmarks/orbit_cost.py's table of its JSON (regenerate with
    ``python -m benchmarks.orbit_cost --update-docs``); every converged orbit there is within its tolerance."""
    import json
    import re

    from benchmarks.orbit_cost import DOCS, JSON, MARK, table

    data = json.loads(JSON.read_text())
    block = re.search(rf"<!-- {MARK} -->\n(.*?)\n<!-- /{MARK} -->", DOCS.read_text(), re.S)
    assert block is not None and block.group(1).strip() == table(data).strip()
    for case in data["cases"].values():
        for o in case["orbits"].values():
            assert not o["converged"] or o["residual_over_d0"] <= case["orbit_keys"]["orbit_tol"]
