"""The periodic state directly: Newton-Krylov shooting on the period map (``softprop orbit MODEL``).

A quasi-steady engine (the Stokesian engine of minimal, ring, capsule, rbc_stokes; the slit engine of
``rbc --set engine=slit`` and ``capsule --set engine=slit``) has no fluid memory: the node positions X at the
start of a period determine the next period completely. Its *period map* ``P: X -> X(t + T)`` is one period of the
run core (:func:`softprop.core.loop.run` from a :class:`~softprop.core.state.RunState` at t = 0 holding X), and the
periodic state of the cell is a relative periodic orbit ``P(X*) = X* + dx e_x + dz e_z``: the flow u(y) e_x (and
the slit's Fourier solve) does not change under translations in x and z, so the orbit is a shape that comes back
translated.

Conditions (docs/orbit.md)
--------------------------
* phase: the period starts where the waveform starts (t = 0 mod T, the start of the forward section); it is fixed
  by the flow, not an unknown;
* translation: the centroid's x and z are pinned at their values c0 of the start state. With the shift
  ``S(Y) = Y - (mean_x(Y) - c0_x) e_x - (mean_z(Y) - c0_z) e_z`` the orbit is the zero of
  ``F(X) = S(P(X)) - X`` (3N unknowns, 3N equations): F = 0 pins X's centroid at c0 and gives
  ``P(X) = X + dx e_x + dz e_z`` with ``dx = mean_x(P(X)) - c0_x``. The linearisation ``M = DS DP`` has the
  multipliers of DP with the two neutral translation multipliers 1 replaced by 0: they are projected out of the
  Newton system (which is therefore regular) and of the multipliers reported.

Method
------
Newton on F, globalised by a trust region: the **hookstep** on the GMRES Krylov subspace (``solver = hookstep``,
the default; Viswanath 2007, J. Fluid Mech. 580:339; 2009, Phil. Trans. R. Soc. A 367:561). Each Newton step
builds the Arnoldi basis of ``M - I`` from ``-F`` (:func:`arnoldi`), ``M v`` by a one-sided finite difference of P:
``M v = S'(P(X + e v / |v|_inf) - P(X)) |v|_inf / e`` with ``e = jvp_step d0`` (one period map per product); a
trial step minimises the Krylov model of |F| within the radius (:func:`hook`) and costs one map; the ratio of the
actual to the predicted reduction adapts the radius, and a refused trial is retried in the same Krylov space. The
search keeps the mirror symmetries (y, z) that the start state and its map keep (``symmetry = auto``). The forcing
term aims each Newton step at the tolerance (``rtol = 0.3 orbit_tol / |F|``, at most 0.1), so near the orbit one
Newton step usually converges. ``solver = newton_picard`` (:func:`newton_picard`; Lust, Roose, Spence &
Champneys 1998, SIAM J. Sci. Comput. 19:1188) splits the problem instead: Newton on the subspace of the multipliers
above ``picard_rho`` (:func:`dominant_subspace`, Rayleigh-Ritz, its dimension adaptive; its Rayleigh-Ritz values
are reported as ``subspace_multipliers``), Picard (the plain period) on the complement, whose multipliers are
below rho. At A = 1, ``half_period = yes`` shoots on the half-period map G = R_x Q+ (:class:`FirstSection`, then
the mirror x -> -x about a fixed plane, :func:`x_mirror`): P = G^2, and G's relative orbits step zero per period.
``solver = newton`` is the earlier globalisation: scipy's GMRES and a step halved
(at most three times) while it does not reduce the residual. ``solver = scipy`` uses
:func:`scipy.optimize.newton_krylov` on the same F instead (measured in docs/orbit.md). The Floquet multipliers are
the leading eigenvalues of M at the orbit: by Arnoldi (:func:`scipy.sparse.linalg.eigs`, a fixed start vector) on
the same products, or the dense Jacobian (3N products) for small particles (3N <= 4 x ``multipliers``); the orbit
is ``stable`` when none lies outside the unit circle by more than ``neutral_tol`` (those within it are counted as
``marginal``: rotations the flow does not see at linear order, a spherical capsule's material rotations).

The search is resumable: every period map is stored in ``OUT/maps/`` under the hash of (configuration, input state
bytes), written atomically; the algorithm is deterministic, so a rerun replays the stored maps by key and continues
from the same iterate. The adaptive integrators are refused (their step sequence changes with X, so P is not
differentiable on the scale of rtol: the finite-difference products would be noise) and the phase fast-forward is
off in the period map (its jump is a threshold decision of the state).
"""
from __future__ import annotations

import hashlib
import io
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from softprop.errors import ParameterError

#: version of ``softprop orbit --json`` (bumped when a key is added, removed or changes meaning; 3: ``start_from``,
#: ``start_run_periods``)
SCHEMA_VERSION = 3

#: the orbit's own keys (beside the model's run keys): default, type, (lo, hi), doc
ORBIT_KEYS = {
    "start_periods": (2, int, (0, 10_000), "plain periods from the start shape before the search"),
    "start_from": ("", str, None, "a run folder of the same configuration (any number of periods): the search "
                                  "starts from its checkpoint's state instead of the start shape (then "
                                  "start_periods more plain periods)"),
    "orbit_tol": (1e-9, float, (1e-15, 1.0), "residual tolerance |P(X) - X - dx e_x - dz e_z| / d0 (largest node)"),
    "max_maps": (60, int, (1, 100_000), "most period maps of the Newton search (residuals and products), start "
                                        "and multipliers not counted"),
    "jvp_step": (1e-6, float, (1e-12, 1e-2), "finite-difference step of the products M v, in d0 (largest node)"),
    "multipliers": (8, int, (0, 50), "leading Floquet multipliers to compute (0: none)"),
    "multiplier_products": (0, int, (0, 1000), "0: the multipliers by ARPACK (implicit restarts to 1e-6, at least "
                                               "20 products); m > 0: the Ritz values of one Arnoldi space of m "
                                               "products, with their residual bounds (cheap where the spectrum "
                                               "decays within a period)"),
    "krylov_dim": (30, int, (1, 1000), "most GMRES products per Newton step (newton_picard: the subspace's most "
                                       "dimension)"),
    "neutral_tol": (1e-4, float, (0.0, 0.5), "multipliers this close to the unit circle are neutral (marginal)"),
    "solver": ("hookstep", str, ("hookstep", "newton", "scipy", "newton_picard"),
               "hookstep (trust-region Newton on the GMRES Krylov subspace), newton (own Newton + scipy GMRES, "
               "halving line search), scipy (newton_krylov) or newton_picard (Newton on the dominant multipliers' "
               "subspace, plain periods on the rest)"),
    "symmetry": ("auto", str, ("auto", "none"),
                 "hookstep, newton_picard: auto (search within the mirror symmetries y -> -y, z -> -z that the start "
                 "state and its period map keep) or none"),
    "trust_radius": (0.0, float, (0.0, 10.0), "hookstep: the first trust radius, RMS node displacement in d0 "
                                              "(0: the first Newton step's length)"),
    "half_period": ("no", str, ("no", "yes"),
                    "A = 1 only: shoot on the half-period map G = R_x Q+ (the forward section, then the mirror "
                    "x -> -x), whose relative orbits step zero per period (P = G^2)"),
    "picard_rho": (0.5, float, (0.01, 0.99), "newton_picard: multipliers with |m| above it are solved by Newton on "
                                             "their subspace (its dimension: at most krylov_dim), the rest by "
                                             "Picard (plain periods), which contract them by rho per period"),
}

#: name of the result file and the folder of stored period maps in ``--out``
RESULT = "orbit.json"
MAPS = "maps"
#: the Ritz vectors of the multipliers (multiplier_products > 0): x (3, N), vectors (k, 3, N) complex,
#: multipliers (k,)
MODES = "modes.npz"


def split_keys(values: dict) -> tuple[dict, dict]:
    """(orbit settings with defaults, the model's run keys) of flat ``values``; a bad orbit value is one
    ParameterError naming the key and its range."""
    from softprop.config import as_params

    values = as_params(values, "values")
    opts = {}
    for k, (default, typ, rng, doc) in ORBIT_KEYS.items():
        v = values.pop(k, default)
        if typ is str and rng is None:
            v = str(v)
        elif typ is str:
            if v not in rng:
                raise ParameterError(k, f"must be one of {', '.join(rng)}, got {v!r}")
        else:
            from softprop.config import coerce

            v = coerce(k, v, typ)
            lo, hi = rng
            if not lo <= v <= hi:
                raise ParameterError(k, f"must be in [{lo:g}, {hi:g}] ({doc}), got {v!r}")
        opts[k] = v
    return opts, values


class OutOfMaps(Exception):
    """The search's budget of period maps (``max_maps``) is spent."""


# --------------------------------------------------------------------------------------------------------------
# the period map of a model's engine


@dataclass
class PeriodMap:
    """One model's quasi-steady engine and the period map of its node positions (see the module docstring).

    Attributes
    ----------
    engine, waveform, loop : the run core's engine, its waveform, the loop's options (fast-forward off)
    params : dict
        The model's resolved configuration (its hash keys the stored maps and the continuation checkpoint).
    regime : softprop.core.summary.Regime
    walled : bool
        A walled engine (lattice units in the output).
    """

    model: str
    engine: object
    waveform: object
    loop: object
    params: dict
    regime: object
    walled: bool
    volume_change: object = None
    cache_dir: Path | None = None
    log: object = None
    computed: int = 0
    replayed: int = 0
    #: the half-period map G = R_x Q+ instead of P (``half_period = yes``): the node permutation of the mirror
    #: x -> 2 plane - x (node perm[i] mirrored lands on node i) and the fixed plane (length units)
    mirror: np.ndarray | None = None
    plane: float = 0.0
    config_hash: str = field(init=False, default="")

    def __post_init__(self):
        from softprop.io.checkpoint import config_hash

        self.config_hash = config_hash(self.params)
        self.d0 = float(self.engine.particle.d0)

    @property
    def n(self) -> int:
        return 3 * self.engine.particle.n_beads

    def key(self, x: np.ndarray) -> str:
        # the half-period map's images are another function's: keyed apart from P's in the same store
        h = hashlib.sha256((self.config_hash + (":half-period" if self.mirror is not None else "")).encode())
        h.update(np.ascontiguousarray(x, dtype=np.float64).tobytes())
        return h.hexdigest()[:40]

    def __call__(self, x: np.ndarray, what: str = "") -> np.ndarray:
        """P(x): x (3, N) at the period start -> the positions one period later (stored, or replayed)."""
        from softprop.core.loop import run
        from softprop.core.state import RunState

        x = np.ascontiguousarray(x, dtype=np.float64)
        path = self.cache_dir / f"{self.key(x)}.npz" if self.cache_dir is not None else None
        if path is not None and path.is_file():
            try:
                with np.load(path, allow_pickle=False) as d:
                    xin, y = d["x"], d["y"]
                if xin.shape == x.shape and np.array_equal(xin, x):
                    self.replayed += 1
                    self._say(what, True)
                    return np.array(y)
            except (OSError, ValueError, KeyError):
                pass  # a damaged file is computed again (and replaced)
        t0 = time.perf_counter()
        if self.mirror is None:
            y = run(self.engine, self.waveform, 1, self.loop, state=RunState(t=0.0, x=x.copy())).x
        else:  # G: the forward section, then the mirror x -> 2 plane - x with the mesh's labels
            y = run(self.engine, FirstSection(self.waveform), 1, self.loop, state=RunState(t=0.0, x=x.copy())).x
            y = y[:, self.mirror].copy()
            y[0] = 2.0 * self.plane - y[0]
        y = np.ascontiguousarray(y, dtype=np.float64)
        self.computed += 1
        if path is not None:
            from softprop.io.atomic import atomic_file

            buf = io.BytesIO()
            np.savez(buf, x=x, y=y)
            with atomic_file(path, "wb") as fh:
                fh.write(buf.getvalue())
        self._say(what, False, time.perf_counter() - t0)
        return y

    def _say(self, what: str, cached: bool, wall: float = 0.0) -> None:
        if self.log is not None:
            self.log(f"orbit: period map {self.computed + self.replayed} ({what})"
                     + (" replayed" if cached else f" {wall:.1f} s"))


class FirstSection:
    """A waveform's first section alone, with the waveform's period and amplitude: one "period" of the run core
    over it is the forward section Q+ (the half-period map's first half)."""

    def __init__(self, waveform):
        self.waveform = waveform
        self.period = waveform.period

    def sections(self):
        return self.waveform.sections()[:1]

    def __call__(self, t):
        return self.waveform(t)


def x_mirror(x: np.ndarray, d0: float) -> np.ndarray | None:
    """The node permutation of the mirror x -> -x through the centroid of x (3, N) (node ``perm[i]`` mirrored lies
    on node i to :data:`MIRROR_TOL` d0), or None where the node set has no such mirror."""
    m = x.copy()
    m[0] = 2.0 * x[0].mean() - m[0]
    d2 = ((m[:, :, None] - x[:, None, :]) ** 2).sum(axis=0)
    j = d2.argmin(axis=1)
    if len(set(j.tolist())) != j.size or math.sqrt(float(d2[np.arange(j.size), j].max())) > MIRROR_TOL * d0:
        return None
    return j


def build(model: str, values: dict, half_period: bool = False) -> PeriodMap:
    """The :class:`PeriodMap` of ``model`` with its run keys ``values`` (``softprop run MODEL`` keys), built by its
    engine's registry entry as a run is (:meth:`softprop.engines.EngineSpec.build`); an engine without a
    quasi-steady period map (the registry's ``quasi_steady``: the lattice carries its PDFs, the fluid's memory), or
    an adaptive integrator, is one ParameterError. With ``half_period`` the map is G = R_x Q+ (the forward section,
    then the mirror x -> -x about the plane through the start shape's centroid): refused unless A = 1 (two
    sections of equal length) and the start shape has the mirror (a node permutation)."""
    from softprop.api import resolve
    from softprop.engines import get, walled_engines

    cfg = resolve(model, values)
    spec = get(cfg.engine)
    if not spec.quasi_steady:
        able = ", ".join(n for n in walled_engines() if get(n).quasi_steady)
        raise ParameterError("engine", f"{cfg.engine} carries a fluid state (the flow's memory) that a period "
                                       f"map of the node positions does not; the orbit needs a quasi-steady "
                                       f"engine: {able}")
    built = spec.build(cfg)
    engine, wf, regime = built.engine, built.waveform, built.regime
    # the period map runs without the phase fast-forward (a threshold decision of the state)
    loop = replace(getattr(built.options, "loop", built.options), fast_forward=0.0)
    params, walled = cfg.run_identity()[1], spec.walls
    if engine.scheme.adaptive:
        raise ParameterError("integrator", f"{engine.scheme.name} is adaptive: its step sequence changes with the "
                                           "state, so the period map is not differentiable on the scale of rtol; "
                                           "the orbit needs a fixed-step scheme (e.g. --set integrator=rk4 with dt)")
    particle = engine.particle
    mirror, plane = None, 0.0
    if half_period:
        secs = wf.sections()
        if params.get("A") != 1.0 or len(secs) != 2 or not math.isclose(secs[0].t1 - secs[0].t0,
                                                                          secs[1].t1 - secs[1].t0):
            raise ParameterError("half_period", f"needs the symmetric waveform A = 1 (the backward section the "
                                                f"forward one reversed), got A = {params.get('A')!r}")
        x0 = engine.initial_positions()
        mirror = x_mirror(x0, float(particle.d0))
        if mirror is None:
            raise ParameterError("half_period", "the start shape has no mirror x -> -x (a node permutation)")
        plane = float(x0[0].mean())
    return PeriodMap(model=model, engine=engine, waveform=wf, loop=loop, params=params, regime=regime,
                     walled=walled, volume_change=particle.volume_change, mirror=mirror, plane=plane)


# --------------------------------------------------------------------------------------------------------------
# the shooting problem

#: the translation axes factored out (x: the flow direction; z: the flow and the slit are uniform along z)
AXES = (0, 2)


class Shooting:
    """F(X) = S(P(X)) - X and its products M v = S'(DP v) (module docstring), on flat (3N,) vectors."""

    def __init__(self, pm: PeriodMap, x0: np.ndarray, jvp_step: float, budget: int | None):
        self.pm = pm
        self.shape = x0.shape
        self.c0 = np.asarray(x0, float).mean(axis=1)
        self.eps = jvp_step * pm.d0
        self.budget = budget
        self.used = 0
        self.phase = ""
        self.mirrors: list[tuple[int, np.ndarray]] = []
        #: newton_picard: the Rayleigh-Ritz values (complex, largest |m| first) of the last dominant subspace, and
        #: its basis (n, s), where the next build starts
        self.subspace: np.ndarray | None = None
        self.subspace_basis: np.ndarray | None = None

    def symmetrise(self, v: np.ndarray) -> np.ndarray:
        """v (flat) projected onto the displacements that every mirror of :attr:`mirrors` keeps: (v + R v) / 2 per
        mirror, R v the mirrored field at the mirrored nodes (the mirrors commute, so applying them in turn is the
        projection onto their common invariant subspace)."""
        v = np.array(v, dtype=np.float64).reshape(self.shape)
        for a, perm in self.mirrors:
            m = v[:, perm].copy()
            m[a] = -m[a]
            v = 0.5 * (v + m)
        return v.ravel()

    def _map(self, x: np.ndarray, what: str) -> np.ndarray:
        if self.budget is not None and self.used >= self.budget:
            raise OutOfMaps
        self.used += 1
        return self.pm(x.reshape(self.shape), f"{self.phase}{what}")

    def shift(self, y: np.ndarray) -> np.ndarray:
        """S(Y): Y translated so that its centroid's x and z are c0's."""
        y = np.array(y, dtype=np.float64, copy=True)
        for a in AXES:
            y[a] -= y[a].mean() - self.c0[a]
        return y

    def residual(self, x: np.ndarray, what: str = "residual"):
        """(F(x) flat, P(x) (3, N))."""
        y = self._map(x, what)
        return (self.shift(y) - x.reshape(self.shape)).ravel(), y

    def trial(self, x: np.ndarray, what: str = "trial"):
        """:meth:`residual` of a trial step; a step so long that the run fails in it (a blow-up check: volume
        drift, an inverted face, a node at the wall) is a refused trial, F = inf (the failure is deterministic,
        so a resumed search refuses it again)."""
        from softprop.errors import SimulationError

        try:
            return self.residual(x, what)
        except SimulationError as e:
            if self.pm.log is not None:
                self.pm.log(f"orbit: {self.phase}{what}: the run failed ({e}): refused")
            return np.full(x.size, np.inf), None

    def report(self, rn: float, y: np.ndarray, x: np.ndarray) -> None:
        """A progress line: the residual of an iterate and its step."""
        if self.pm.log is not None:
            dx = (float(y[0].mean()) - self.c0[0]) / self.pm.d0
            self.pm.log(f"orbit: {self.phase}residual {rn:.3e} d0, dx/d0 = {dx:+.10g}")

    def norm(self, r: np.ndarray) -> float:
        """The largest node displacement of a residual, in d0."""
        return float(np.linalg.norm(r.reshape(self.shape), axis=0).max()) / self.pm.d0

    def product(self, x: np.ndarray, y: np.ndarray, v: np.ndarray, what: str = "product") -> np.ndarray:
        """M v at x (y = P(x)): a one-sided difference with the largest component of the step ``eps``."""
        s = float(np.abs(v).max())
        if s == 0.0 or not math.isfinite(s):
            return np.zeros_like(v)
        yp = self._map(x + (self.eps / s) * v, what)
        d = yp - y
        for a in AXES:
            d[a] -= d[a].mean()
        return d.ravel() * (s / self.eps)


#: a node set is mirror-symmetric when every mirrored node lies this close (in d0) to a node of the set
MIRROR_TOL = 1e-9


def mirror_symmetries(x: np.ndarray, y: np.ndarray, d0: float) -> list[tuple[int, np.ndarray]]:
    """The mirrors y -> -y and z -> -z (through x's centroid) that both the state x (3, N) and its image y = P(x)
    keep, as (axis, node permutation): node ``perm[i]`` mirrored is node i. The image is the test of the dynamics:
    a map that does not commute with the mirror takes a symmetric state to an asymmetric one (the walls' mid-plane
    and the flow u(y) symmetric about it, the slit's z; a shear flow, an off-centre cell fail it)."""
    out = []
    c = x.mean(axis=1)
    for a in (1, 2):
        perms = []
        for z in (x, y):
            m = z.copy()
            m[a] = 2.0 * c[a] - m[a]
            # nearest node of each mirrored node (N^2 distances: N <= a few thousand)
            d2 = ((m[:, :, None] - z[:, None, :]) ** 2).sum(axis=0)
            j = d2.argmin(axis=1)
            if len(set(j.tolist())) != j.size or math.sqrt(float(d2[np.arange(j.size), j].max())) > MIRROR_TOL * d0:
                break
            perms.append(j)
        if len(perms) == 2 and np.array_equal(perms[0], perms[1]):
            out.append((a, perms[0]))
    return out


def newton(sh: Shooting, x0: np.ndarray, tol: float, krylov_dim: int):
    """Own Newton-GMRES on F; returns (x, y = P(x), F(x), history of |F| / d0, Newton steps, converged)."""
    from scipy.sparse.linalg import LinearOperator, gmres

    x = x0.ravel().copy()
    hist = []
    steps = 0
    sh.phase = "newton 0: "
    r, y = sh.residual(x)
    rn = sh.norm(r)
    hist.append(rn)
    sh.report(rn, y, x)
    try:
        while rn > tol:
            # the products of this step: krylov_dim, or what the budget leaves beside the step's residual and
            # GMRES's closing check of its true residual (one more product); the Arnoldi vectors do not depend on
            # the cap, so a rerun with a larger budget replays these products
            left = None if sh.budget is None else sh.budget - sh.used - 2
            if left is not None and left < 1:
                return x, y, r, hist, steps, False
            dim = krylov_dim if left is None else min(krylov_dim, left)
            steps += 1
            sh.phase = f"newton {steps}: "
            eta = min(0.1, max(1e-12, 0.3 * tol / rn))
            n_prod = [0]

            def mv(v, x=x, y=y):
                n_prod[0] += 1
                return sh.product(x, y, np.asarray(v, float).ravel(), f"product {n_prod[0]}") - v

            A = LinearOperator((x.size, x.size), matvec=mv, dtype=np.float64)
            d, _ = gmres(A, -r, rtol=eta, atol=0.0, restart=dim, maxiter=1)
            lam = 1.0
            for _ in range(4):
                r_new, y_new = sh.residual(x + lam * d)
                rn_new = sh.norm(r_new)
                if rn_new < rn or lam < 0.2:
                    break
                lam *= 0.5
            x, r, y, rn = x + lam * d, r_new, y_new, rn_new
            hist.append(rn)
            sh.report(rn, y, x)
    except OutOfMaps:
        return x, y, r, hist, steps, False
    return x, y, r, hist, steps, True


def arnoldi(mv, b: np.ndarray, kmax: int, eta: float):
    """GMRES's Arnoldi process on ``A v = mv(v)`` from ``b``: (V (n, k+1) orthonormal, H (k+1, k) with
    A V[:, :k] = V H, beta = |b|, k). Stops at ``kmax`` products, at a least-squares residual
    min_y |beta e1 - H y| <= eta beta (GMRES's own test), or at an invariant subspace (a breakdown; V's last
    column is then zero). ``mv`` maps (n,) to (n,); ``b`` is (n,). The Gram-Schmidt pass is repeated once (the classical "twice is enough"): the slit's products carry 1e-7
    relative difference noise, and orthogonality lost to it would make the trust-region model wrong."""
    n = b.size
    beta = float(np.linalg.norm(b))
    V = np.zeros((n, kmax + 1))
    H = np.zeros((kmax + 1, kmax))
    V[:, 0] = b / beta
    k = 0
    while k < kmax:
        w = mv(V[:, k])
        for _ in range(2):
            h = V[:, :k + 1].T @ w
            w = w - V[:, :k + 1] @ h
            H[:k + 1, k] += h
        H[k + 1, k] = float(np.linalg.norm(w))
        k += 1
        e1 = np.zeros(k + 1)
        e1[0] = beta
        yk = np.linalg.lstsq(H[:k + 1, :k], e1, rcond=None)[0]
        if H[k, k - 1] <= 1e-14 * beta:
            break  # an invariant subspace: the least-squares solution is exact there
        V[:, k] = w / H[k, k - 1]
        if np.linalg.norm(e1 - H[:k + 1, :k] @ yk) <= eta * beta:
            break
    return V[:, :k + 1], H[:k + 1, :k], beta, k


def hook(H: np.ndarray, c, delta: float):
    """The hookstep of the Krylov model: the y (k,) minimising |c - H y| subject to |y| <= delta (Viswanath 2007,
    J. Fluid Mech. 580:339, sec. 3; 2009, Phil. Trans. R. Soc. A 367:561); ``c`` (k+1,) or a number beta for
    beta e1 (the model of the space's own start). With H = U S W^T and p = U^T c the minimiser is y = W z,
    z_i = s_i p_i / (s_i^2 + mu), mu = 0 (the Newton step) when that is inside the region, else the mu >= 0 with
    |z| = delta: the step turns from the Newton direction, in which the small singular values (the slow
    multipliers, m close to 1) make it long, towards the steepest descent of the model. Returns (y, mu)."""
    U, s, Wt = np.linalg.svd(H, full_matrices=False)
    p = c * U[0] if np.ndim(c) == 0 else U.T @ np.asarray(c, dtype=np.float64)
    keep = s > s[0] * 1e-13
    s, p, Wt = s[keep], p[keep], Wt[keep]
    z = p / s
    if np.linalg.norm(z) <= delta * (1.0 + 1e-10):  # (1 + 1e-10): a radius set to the Newton step's own length
        return Wt.T @ z, 0.0
    # |z(mu)| decreases monotonically from |z(0)| > delta to 0; |z(mu)| <= |s p| / mu bounds the root
    lo, hi = 0.0, float(np.linalg.norm(s * p)) / delta
    for _ in range(200):
        mu = 0.5 * (lo + hi)
        if np.linalg.norm(s * p / (s * s + mu)) > delta:
            lo = mu
        else:
            hi = mu
        if hi - lo <= 1e-14 * hi:
            break
    mu = hi  # the inside end: |y| <= delta
    return Wt.T @ (s * p / (s * s + mu)), mu


#: the trust region's ratio thresholds actual / predicted reduction of |F|^2 (Dennis & Schnabel 1996, sec. 6.4;
#: Viswanath's choices): below REJECT the step is refused and the region shrinks, below SHRINK it is accepted and
#: the region shrinks, above GROW (with the step at the region's edge) the region doubles
TR_REJECT, TR_SHRINK, TR_GROW = 0.01, 0.25, 0.75
#: after a step cut by the trust region the next step is first sought in the same Krylov space (its Jacobian is
#: the last point's, stale by the map's curvature over one radius): one period map a step instead of a new space,
#: while that model predicts a reduction of |F|^2 of at least REUSE_MIN and its trials are accepted
REUSE_MIN = 0.01


def hookstep(sh: Shooting, x0: np.ndarray, tol: float, krylov_dim: int, trust_radius: float = 0.0,
             symmetry: str = "auto"):
    """Newton-Krylov globalised by a trust region: the hookstep on the GMRES Krylov subspace of each Newton step.

    Each Newton step builds the Krylov space of ``M - I`` from ``-F`` (:func:`arnoldi`, at most ``krylov_dim``
    products, forcing term as :func:`newton`'s); a trial is the :func:`hook` step of the radius ``delta`` (one
    period map: its residual). The ratio rho of the actual to the model's predicted reduction of |F|^2 adapts the
    radius: a trial with rho < ``TR_REJECT`` is refused and the next hookstep is taken *in the same Krylov space*
    with the radius cut to 0.1-0.5 of the step (no new products: a rejection costs one map, not a Krylov space);
    rho < ``TR_SHRINK`` halves the radius, rho > ``TR_GROW`` at the edge doubles it. After a step cut by the
    region the next one is first sought in the same space (:data:`REUSE_MIN`: one map a step; a refusal there
    builds a new space at the same point). The radius is the RMS node displacement (|d| / sqrt(N), in d0);
    ``trust_radius`` = 0 starts it at the first Newton step's length, so a search where full Newton steps work is
    the :func:`newton` search step for step. With ``symmetry = auto`` the residual and the products are projected
    onto the mirror symmetries the start state and its image keep (:func:`mirror_symmetries`).

    Parameters
    ----------
    sh : Shooting
        The shooting problem (its budget of maps, products, residuals).
    x0 : numpy.ndarray, shape (3, N) or (3N,)
        The start iterate: node positions at the period start (simulation or lattice length units).
    tol : float
        ``orbit_tol``: the residual (largest node, in d0) at which the search stops.
    krylov_dim : int
        Most products of one Krylov space.
    trust_radius : float
        The first radius, RMS node displacement in d0 (0: the first Newton step's length).
    symmetry : {"auto", "none"}

    Returns
    -------
    The same as :func:`newton`: (x (3N,), P(x) (3, N), F(x) (3N,), residual history (d0), Newton steps, converged).
    """
    x = x0.ravel().copy()
    hist = []
    steps = 0
    scale = sh.pm.d0 * math.sqrt(x.size / 3)  # |d| of an RMS node displacement of one d0
    delta = trust_radius * scale if trust_radius > 0 else None
    sh.phase = "newton 0: "
    r, y = sh.residual(x)
    rn = sh.norm(r)
    hist.append(rn)
    sh.report(rn, y, x)
    log = sh.pm.log
    if symmetry == "auto":
        sh.mirrors = mirror_symmetries(x.reshape(sh.shape), y, sh.pm.d0)
        if log is not None and sh.mirrors:
            log("orbit: the search keeps the mirror symmetries " + ", ".join(f"{'xyz'[a]} -> -{'xyz'[a]}"
                                                                             for a, _ in sh.mirrors))
    reuse = None  # (V, H, k) of the last Krylov space while its steps are cut by the region and accepted
    try:
        while rn > tol:
            f0 = float(r @ r)
            sh.phase = f"newton {steps + 1}: "
            fresh = reuse is None
            if fresh:
                # the products of this step: krylov_dim, or what the budget leaves beside one trial's residual;
                # the Arnoldi vectors do not depend on the cap, so a rerun with a larger budget replays them
                left = None if sh.budget is None else sh.budget - sh.used - 1
                if left is not None and left < 1:
                    return x, y, r, hist, steps, False
                dim = krylov_dim if left is None else min(krylov_dim, left)
                eta = min(0.1, max(1e-12, 0.3 * tol / rn))
                n_prod = [0]

                def mv(v, x=x, y=y):
                    n_prod[0] += 1
                    return sh.symmetrise(sh.product(x, y, v, f"product {n_prod[0]}")) - v

                V, H, beta, k = arnoldi(mv, sh.symmetrise(-r), dim, eta)
                c = np.zeros(k + 1)
                c[0] = beta
                if log is not None:  # the space's Ritz values of M: its slow multipliers, for free
                    ritz = np.linalg.eigvals(H[:k, :k]) + 1.0
                    ritz = ritz[np.argsort(-np.abs(ritz), kind="stable")][:6]
                    log(f"orbit: newton {steps + 1}: Krylov space of {k} products, Ritz multipliers "
                        + ", ".join(f"{z.real:.4f}{z.imag:+.4f}i" if z.imag else f"{z.real:.4f}" for z in ritz))
                if delta is None:
                    delta = float(np.linalg.norm(hook(H, beta, math.inf)[0]))
            else:
                # the model of the last space at the new point: F(x + V y) ~ r + V H y (the Jacobian of the last
                # point, stale by the curvature over one step); the part of r outside the space stays
                V, H, k = reuse
                c = -(V.T @ r)
            perp = max(f0 - float(c @ c), 0.0)
            trial = 0
            accepted = False
            while True:
                trial += 1
                yk, mu = hook(H, c, delta)
                d = V[:, :k] @ yk
                dn = float(np.linalg.norm(yk))
                model = perp + float(np.sum((c - H @ yk) ** 2))
                pred = f0 - model
                if not fresh and pred <= REUSE_MIN * f0:
                    break  # the last space has nothing left to give here: a new one, no map spent
                r_new, y_new = sh.trial(x + d, f"trial {trial}" + ("" if fresh else " (last space)"))
                f1 = float(r_new @ r_new)
                rho = (f0 - f1) / pred if pred > 0 else -math.inf
                if not math.isfinite(rho):
                    rho = -math.inf
                if log is not None:
                    log(f"orbit: newton {steps + 1}: trial {trial}{'' if fresh else ' in the last space'}: |d| = "
                        f"{dn / scale:.3e} d0 rms ({'Newton' if mu == 0.0 else 'hook'}), |F| "
                        f"{math.sqrt(f0) / scale:.3e} -> {math.sqrt(max(f1, 0.0)) / scale:.3e} d0 rms (model "
                        f"{math.sqrt(model) / scale:.3e}), rho = {rho:.3g}")
                if rho >= TR_REJECT:
                    accepted = True
                    break
                if not fresh:
                    break  # refused in the stale space: a new space at the same point, the radius kept
                # refused: a smaller region in the same Krylov space; the quadratic along d through f0, its slope
                # 2 r.(A d) = -2 c.(H y) and f1 places the cut (Dennis & Schnabel's backtrack), within 0.1-0.5
                slope = -2.0 * float(c @ (H @ yk))
                curv = f1 - f0 - slope
                cut = -slope / (2.0 * curv) if curv > 0 and math.isfinite(f1) else 0.1
                delta = min(max(cut, 0.1), 0.5) * dn
                if delta <= 1e-12 * scale:
                    return x, y, r, hist, steps, False  # no descent left in this Krylov space
            if not accepted:
                reuse = None
                continue
            steps += 1
            if rho < TR_SHRINK:
                delta = 0.5 * dn
            elif rho > TR_GROW and mu > 0.0:
                delta = 2.0 * delta
            # a step cut by the region leaves the orbit beyond it: the next step tries the same space first
            reuse = (V, H, k) if mu > 0.0 else None
            x, r, y = x + d, r_new, y_new
            rn = sh.norm(r)
            hist.append(rn)
            sh.report(rn, y, x)
    except OutOfMaps:
        return x, y, r, hist, steps, False
    return x, y, r, hist, steps, True


#: Newton-Picard (``solver = newton_picard``): a dominant subspace is converged when every Schur vector of its
#: Rayleigh-Ritz matrix is invariant under M to NP_RITZ_TOL (|M z - V T z|, for multipliers of size ~1)
NP_RITZ_TOL = 0.005
#: a whole (uncut) Newton-Picard step whose residual is more than NP_MODEL times its model's rebuilds the
#: subspace at the new point: the linear model is then limited by the subspace's stale Jacobian or a missing mode
NP_MODEL = 2.0
#: most trials of one step (each one period map) before the subspace is rebuilt (or, a fresh one, the search stops)
NP_TRIALS = 6


@dataclass
class Subspace:
    """The dominant subspace of Newton-Picard at the point where its products were taken.

    Attributes
    ----------
    V : numpy.ndarray, shape (n, s)
        Orthonormal basis (real Schur vectors of the Rayleigh-Ritz matrix), s the multipliers above ``picard_rho``.
    W : numpy.ndarray, shape (n, s)
        M V by the products (finite differences of the period map), exact for this V.
    G : numpy.ndarray, shape (s, s)
        V^T M V, quasi-upper-triangular (real Schur form): its eigenvalues are the dominant multipliers.
    ritz : numpy.ndarray, complex, shape (k,)
        Every Rayleigh-Ritz value of the space built (dominant ones and the rest), largest |m| first.
    products : int
        Period maps the build took.
    """

    V: np.ndarray
    W: np.ndarray
    G: np.ndarray
    ritz: np.ndarray
    products: int


def dominant_subspace(mv, start: np.ndarray | None, b: np.ndarray, kmax: int, rho: float) -> Subspace:
    """The invariant subspace of M for the multipliers with |m| > ``rho``, by Rayleigh-Ritz on a space grown one
    product at a time (Lust, Roose, Spence & Champneys 1998, SIAM J. Sci. Comput. 19:1188, sec. 3: subspace
    iteration with a Rayleigh-Ritz projection; here block-Krylov).

    The space starts with the columns of ``start`` (the last subspace: its images at the new point are one step
    of subspace iteration) and ``b`` (the residual, which the slow modes dominate); each further vector is the
    image's part outside the space of the least converged dominant Schur vector (a Krylov direction). It stops
    when every dominant Schur vector is invariant to :data:`NP_RITZ_TOL` and at least two Ritz values lie below
    rho (the dominant cluster is bracketed), at an invariant subspace, or at ``kmax`` products.

    Parameters
    ----------
    mv : callable
        v (n,) -> M v (n,), one period map each.
    start : numpy.ndarray, shape (n, s0), or None
        Vectors to begin with (orthonormalised here).
    b : numpy.ndarray, shape (n,)
        The vector the Krylov growth starts from (the residual F).
    kmax : int
        Most products (the space's most dimension).
    rho : float
        The threshold |m| of the dominant multipliers.
    """
    import scipy.linalg

    n = b.size
    B = np.zeros((n, kmax))
    A = np.zeros((n, kmax))  # M B
    k = 0

    def add(v) -> bool:
        nonlocal k
        v = np.array(v, dtype=np.float64)
        n0 = float(np.linalg.norm(v))
        if n0 == 0.0 or not math.isfinite(n0):
            return False
        for _ in range(2):  # Gram-Schmidt twice (the products' difference noise, as in arnoldi)
            v -= B[:, :k] @ (B[:, :k].T @ v)
        nv = float(np.linalg.norm(v))
        if nv <= 1e-10 * n0:
            return False  # inside the space already
        B[:, k] = v / nv
        A[:, k] = mv(B[:, k])
        k += 1
        return True

    cand = [] if start is None else list(np.asarray(start).T)
    cand.append(b)
    for v in cand:
        if k >= kmax:
            break
        add(v)
    if k == 0:  # nothing to grow from (a zero residual in the searched class)
        return Subspace(V=np.zeros((n, 0)), W=np.zeros((n, 0)), G=np.zeros((0, 0)), ritz=np.zeros(0, complex),
                        products=0)
    while True:
        G = B[:, :k].T @ A[:, :k]
        T, Z, sdim = scipy.linalg.schur(G, output="real", sort=lambda re, im: math.hypot(re, im) > rho)
        R = A[:, :k] @ Z - B[:, :k] @ (Z @ T)  # the space's residual: zero where it is invariant
        res = np.linalg.norm(R[:, :sdim], axis=0)
        if k >= kmax or (sdim + 2 <= k and (sdim == 0 or float(res.max()) <= NP_RITZ_TOL)):
            break
        j = int(np.argmax(res)) if sdim > 0 else k - 1
        if not add(R[:, j] if sdim > 0 else A[:, k - 1]):
            break  # an invariant subspace: the Rayleigh-Ritz values are M's eigenvalues
    G = B[:, :k].T @ A[:, :k]
    T, Z, sdim = scipy.linalg.schur(G, output="real", sort=lambda re, im: math.hypot(re, im) > rho)
    ritz = np.linalg.eigvals(G)
    ritz = ritz[np.argsort(-np.abs(ritz), kind="stable")]
    Zs = Z[:, :sdim]
    return Subspace(V=B[:, :k] @ Zs, W=A[:, :k] @ Zs, G=T[:sdim, :sdim], ritz=ritz, products=k)


def newton_picard(sh: Shooting, x0: np.ndarray, tol: float, krylov_dim: int, rho: float = 0.5,
                  symmetry: str = "auto"):
    """Newton-Picard shooting (Lust, Roose, Spence & Champneys 1998, SIAM J. Sci. Comput. 19:1188): Newton on the
    subspace of the dominant multipliers (|m| > ``rho``), Picard (the plain period) on its complement.

    V (n, s) is an orthonormal basis of the dominant subspace (:func:`dominant_subspace`: s adapts to the
    multipliers found above rho), W = M V its products at the point it was built, G = V^T M V. A step from x with
    residual r = F(x) lies in span(V, q), q = (I - V V^T) r the residual's part outside V (the Picard direction);
    one product gives M q, so the linear model ``F(x + d) ~ r + (M - I) d`` is known on that space, and the step
    minimises it within the trust radius (:func:`hook`). Inside the radius, with V invariant, the minimum is at
    least as good as the Newton-Picard step ``d = V a + q``, ``(G - I) a = -V^T r - V^T M q`` (Newton on the small
    system with the complement's coupling, Lust et al.'s Gauss-Seidel variant), whose linear residual is
    (I - V V^T) M q: the complement's multipliers, all below rho, contract it, while the slow modes, which make
    Newton's matrix near-singular and the plain run slow, are solved in the small system. A step costs two period maps (M q and
    its trial's residual); a refused trial is retried in the same space with the radius cut (the hookstep's
    quadratic backtrack), and the ratio of the actual to the model's reduction of |F|^2 adapts the radius as in
    :func:`hookstep`. The subspace costs one map per vector and is rebuilt, starting from the last one (its images
    at the new point: a step of subspace iteration) and the residual, when a step from an older subspace does
    worse than a quarter of its model's reduction (its Jacobian is stale by the map's curvature), when a whole
    step leaves more than :data:`NP_MODEL` times the model's residual or more than rho of |F| (a slow mode is
    missing from V, or V's Jacobian is stale), or when :data:`NP_TRIALS` trials of a step are refused. The
    Rayleigh-Ritz values of the last subspace are the dominant multipliers (of the searched symmetric class),
    kept in ``sh.subspace``.

    Parameters
    ----------
    sh : Shooting
        The shooting problem (its budget of maps, products, residuals).
    x0 : numpy.ndarray, shape (3, N) or (3N,)
        The start iterate: node positions at the period start (simulation or lattice length units).
    tol : float
        ``orbit_tol``: the residual (largest node, in d0) at which the search stops.
    krylov_dim : int
        Most vectors (products) of one subspace build.
    rho : float
        ``picard_rho``: the |m| above which a multiplier is the Newton subspace's.
    symmetry : {"auto", "none"}
        As :func:`hookstep`.

    Returns
    -------
    The same as :func:`newton`: (x (3N,), P(x) (3, N), F(x) (3N,), residual history (d0), steps, converged).
    """
    x = x0.ravel().copy()
    hist = []
    steps = 0
    scale = sh.pm.d0 * math.sqrt(x.size / 3)  # |d| of an RMS node displacement of one d0
    log = sh.pm.log
    sh.phase = "newton-picard 0: "
    r, y = sh.residual(x)
    rn = sh.norm(r)
    hist.append(rn)
    sh.report(rn, y, x)
    if symmetry == "auto":
        sh.mirrors = mirror_symmetries(x.reshape(sh.shape), y, sh.pm.d0)
        if log is not None and sh.mirrors:
            log("orbit: the search keeps the mirror symmetries " + ", ".join(f"{'xyz'[a]} -> -{'xyz'[a]}"
                                                                             for a, _ in sh.mirrors))
    sub = None
    delta = math.inf  # the trust radius (|d|, flat), infinite until a step is refused
    builds = 0
    try:
        while rn > tol:
            rs = sh.symmetrise(r)
            if sub is None:
                builds += 1
                sh.phase = f"newton-picard {steps + 1}: subspace {builds}: "
                n_prod = [0]

                def mv(v, x=x, y=y):
                    n_prod[0] += 1
                    return sh.symmetrise(sh.product(x, y, v, f"product {n_prod[0]}"))

                start = sh.subspace_basis
                sub = dominant_subspace(mv, start, rs, krylov_dim, rho)
                sh.subspace = sub.ritz
                sh.subspace_basis = sub.V
                fresh = True
                if log is not None:
                    top = sub.ritz[:8]
                    log(f"orbit: newton-picard {steps + 1}: subspace of {sub.products} products, {sub.G.shape[0]} "
                        f"multipliers above {rho:g}; Ritz multipliers "
                        + ", ".join(f"{z.real:.4f}{z.imag:+.4f}i" if z.imag else f"{z.real:.4f}" for z in top))
            V, W, G = sub.V, sub.W, sub.G
            s = G.shape[0]
            # the Picard direction: the residual's part outside V, and its image (one product: the coupling
            # V^T M q of the complement into the small system, which the residual's slow part can be no larger
            # than, and the complement's own contraction)
            q = rs - V @ (V.T @ rs)
            qn = float(np.linalg.norm(q))
            Y, MY = V, W
            if s == 0 and qn == 0.0:
                return x, y, r, hist, steps, False  # the residual lies outside the searched symmetric class
            if qn > 1e-12 * float(np.linalg.norm(rs)):
                sh.phase = f"newton-picard {steps + 1}: "
                qh = q / qn
                Y, MY = np.column_stack([V, qh]), np.column_stack([W, sh.symmetrise(sh.product(x, y, qh,
                                                                                                "picard product"))])
            # the linear model of F on span(Y): F(x + Y z) ~ r + (M - I) Y z; with V invariant and M q ~ 0 its
            # minimum is the Newton-Picard step (Newton on V, the complement's Picard update), cut to the radius
            Qh, Rh = np.linalg.qr(MY - Y)
            c = -(Qh.T @ rs)
            f0 = float(r @ r)
            perp = max(f0 - float(c @ c), 0.0)
            accepted = False
            fresh_now = fresh
            for trial in range(1, NP_TRIALS + 1):
                z, mu = hook(Rh, c, delta)
                d = Y @ z
                zn = float(np.linalg.norm(z))
                model = perp + float(np.sum((c - Rh @ z) ** 2))
                pred = f0 - model
                r_new, y_new = sh.trial(x + d, f"trial {trial}")
                f1 = float(r_new @ r_new)
                rho_tr = (f0 - f1) / pred if pred > 0 and math.isfinite(f1) else -math.inf
                if log is not None:
                    pic = abs(float(z[-1])) / scale if Y.shape[1] > s else 0.0
                    log(f"orbit: newton-picard {steps + 1}: trial {trial}: |d| = {zn / scale:.3e} d0 rms "
                        f"({'Newton' if mu == 0.0 else 'cut'}; Picard part {pic:.3e}),"
                        f" |F| {math.sqrt(f0) / scale:.3e} -> {math.sqrt(max(f1, 0.0)) / scale:.3e} d0 rms (model "
                        f"{math.sqrt(model) / scale:.3e}), rho = {rho_tr:.3g}")
                if rho_tr >= TR_REJECT:
                    accepted = True
                    break
                # refused: a smaller region in the same space (the hookstep's quadratic backtrack)
                slope = -2.0 * float(c @ (Rh @ z))
                curv = f1 - f0 - slope
                cut = -slope / (2.0 * curv) if curv > 0 and math.isfinite(f1) else 0.1
                delta = min(max(cut, 0.1), 0.5) * zn
                if delta <= 1e-12 * scale:
                    break
            if not accepted:
                if fresh_now:
                    return x, y, r, hist, steps, False  # no descent from a fresh subspace: a stall
                sub = None  # a stale subspace: rebuilt at the same point
                continue
            steps += 1
            if rho_tr < TR_SHRINK:
                delta = 0.5 * zn
            elif rho_tr > TR_GROW and mu > 0.0:
                delta = 2.0 * delta
            x, r, y = x + d, r_new, y_new
            rn = sh.norm(r)
            hist.append(rn)
            sh.report(rn, y, x)
            # rebuilt where the subspace's model no longer holds: a poor prediction from a subspace built before
            # (its Jacobian is stale by the map's curvature over the steps since), or a whole (uncut) step that
            # left more than NP_MODEL times the model's residual (near the orbit, where the model is linear: the
            # stale Jacobian on V, or a slow mode missing from V, limits the contraction) or by more than rho
            # (the complement's multipliers are below rho: a slow mode is missing from V)
            if (not fresh_now and rho_tr < TR_SHRINK) or (mu == 0.0 and (f1 > NP_MODEL ** 2 * model
                                                                       or f1 > rho ** 2 * f0)):
                sub = None
            fresh = False
    except OutOfMaps:
        return x, y, r, hist, steps, False
    return x, y, r, hist, steps, True


def newton_scipy(sh: Shooting, x0: np.ndarray, tol: float, krylov_dim: int):
    """:func:`scipy.optimize.newton_krylov` on F (its own forcing terms, line search and difference step
    ``rdiff = jvp_step``); the same return as :func:`newton`."""
    from scipy.optimize import NoConvergence, newton_krylov

    sh.phase = "newton_krylov: "
    last = {}

    def F(xf):
        r, y = sh.residual(np.asarray(xf, float), "evaluation")
        last["x"], last["r"], last["y"] = np.asarray(xf, float).copy(), r, y
        return r

    ok = True
    try:
        r0 = F(x0.ravel())
        if sh.norm(r0) > tol:
            newton_krylov(F, x0.ravel(), f_tol=tol * sh.pm.d0 / math.sqrt(3), method="gmres",
                          inner_maxiter=krylov_dim, rdiff=sh.eps / max(1.0, float(np.abs(x0).max())),
                          maxiter=10_000)
    except (OutOfMaps, NoConvergence):
        ok = False
    x, r, y = last["x"], last["r"], last["y"]
    rn = sh.norm(r)
    return x, y, r, [rn], None, ok and rn <= tol


def floquet(sh: Shooting, x: np.ndarray, y: np.ndarray, k: int):
    """The ``k`` leading eigenvalues of M at x (the translations projected out), largest |m| first; and the
    products they took."""
    n = x.size
    used0 = sh.used
    sh.phase = "multipliers: "
    if n <= 4 * k:
        cols = [sh.product(x, y, np.eye(1, n, i).ravel(), f"column {i + 1}/{n}") for i in range(n)]
        m = np.linalg.eigvals(np.array(cols).T)
    else:
        from scipy.sparse.linalg import LinearOperator, eigs

        count = [0]

        def mv(v):
            count[0] += 1
            v = np.asarray(v).ravel()
            if np.iscomplexobj(v):  # ARPACK's real operator gets real vectors; kept general
                return sh.product(x, y, v.real, f"product {count[0]}") + 1j * sh.product(x, y, v.imag)
            return sh.product(x, y, v, f"product {count[0]}")

        v0 = np.random.default_rng(0).standard_normal(n)
        m = eigs(LinearOperator((n, n), matvec=mv, dtype=np.float64), k=min(k, n - 2), which="LM", v0=v0,
                 ncv=min(n, max(2 * k + 1, 20)), tol=1e-6, return_eigenvectors=False)
    m = m[np.argsort(-np.abs(m), kind="stable")][:k]
    return m, sh.used - used0


def ritz_multipliers(sh: Shooting, x: np.ndarray, y: np.ndarray, k: int, m: int):
    """The ``k`` leading Ritz values of M at x from one Arnoldi space of ``m`` products (the start vector
    :func:`floquet`'s), largest |m| first, with their residual bounds |M V s - theta V s| = h_{m+1,m} |e_m . s| (s
    the unit Ritz vector in the space; zero on an invariant subspace), and the products they took. Where the
    spectrum decays within a period (one slow mode, the rest fast) a handful of products converges the leading
    multipliers, where ARPACK's restarts need >= 20."""
    n = x.size
    used0 = sh.used
    sh.phase = "multipliers: "
    count = [0]

    def mv(v):
        count[0] += 1
        return sh.product(x, y, v, f"Ritz product {count[0]}/{m}")

    v0 = np.random.default_rng(0).standard_normal(n)
    V, H, _, kk = arnoldi(mv, v0, min(m, n), 0.0)
    theta, S = np.linalg.eig(H[:kk, :kk])
    S = S / np.linalg.norm(S, axis=0)
    tail = float(H[kk, kk - 1]) if H.shape[0] > kk else 0.0
    bounds = np.abs(tail * S[kk - 1, :])
    order = np.argsort(-np.abs(theta), kind="stable")[:k]
    # the Ritz vectors (unit, in the space's orthonormal basis): the modes the multipliers belong to
    vectors = V[:, :kk] @ S[:, order]
    return theta[order], bounds[order], sh.used - used0, vectors


def mode_content(x: np.ndarray, v: np.ndarray, d0: float, faces: np.ndarray | None = None) -> dict:
    """What a mode v (3, N; real, or the real and imaginary parts of a complex one taken together) of the state
    x (3, N) is made of, as fractions of its squared norm: the rigid translations (per axis; x and z are
    projected out of the products, so ~0 there), the rigid rotations about x's centroid (per axis, the
    least-squares fit v ~ t + w x (x - c)), the rest (``deformation``); and its part antisymmetric under each
    mirror of x (``antisymmetric_y``, ``antisymmetric_z``: the node permutation of y -> -y or z -> -z through
    the centroid; None where x is not mirror-symmetric). A tilt of the disc out of the mirror plane is a
    rotation, a lateral offset a translation, a shape change the rest. With the mesh's ``faces`` (F, 3) also
    ``volume``: |grad V . v| / (|grad V| |v|), the mode's share along the enclosed volume's gradient (a map that
    keeps the volume exactly gives it only to a multiplier 1).

    The rigid fields are orthonormalised in the order tx, ty, tz, rx, ry, rz: the per-axis rotation shares are the
    least-squares split only where the state's inertia tensor about its centroid is diagonal in x, y, z (a state
    mirror-symmetric in y and z: the orbits of the walled study); elsewhere their sum is still the rigid share, and
    their split follows that order."""
    parts = [np.real(v), np.imag(v)] if np.iscomplexobj(v) else [np.asarray(v, float)]
    parts = [p.reshape(x.shape) for p in parts if np.abs(p).max() > 0]
    total = sum(float((p * p).sum()) for p in parts)
    r = x - x.mean(axis=1, keepdims=True)
    n = x.shape[1]
    # the six rigid fields, orthonormalised (translations e_a; rotations e_a x r), in order tx ty tz rx ry rz
    fields = []
    for a in range(3):
        e = np.zeros((3, n))
        e[a] = 1.0
        fields.append(e)
    for a in range(3):
        w = np.zeros(3)
        w[a] = 1.0
        fields.append(np.cross(w, r.T).T)
    B = np.stack([f.ravel() for f in fields], axis=1)
    Q, _ = np.linalg.qr(B)
    coef = [Q.T @ p.ravel() for p in parts]
    frac = [sum(float(c[i] ** 2) for c in coef) / total for i in range(6)]
    rigid = sum(frac)
    out = {"translation": frac[:3], "rotation": frac[3:], "deformation": max(0.0, 1.0 - rigid), "volume": None}
    if faces is not None:
        from softprop.hydro.bim import volume_gradient

        g = volume_gradient(np.ascontiguousarray(x, dtype=np.float64), faces).ravel()
        out["volume"] = math.sqrt(sum(float(g @ p.ravel()) ** 2 for p in parts) / total) / float(np.linalg.norm(g))
    mirrors = dict(mirror_symmetries(x, x, d0))
    for a, name in ((1, "antisymmetric_y"), (2, "antisymmetric_z")):
        perm = mirrors.get(a)
        if perm is None:
            out[name] = None
            continue
        anti = 0.0
        for p in parts:
            m = p[:, perm].copy()
            m[a] = -m[a]
            anti += float((0.25 * (p - m) ** 2).sum())
        out[name] = anti / total
    return out


def neutral_check(sh: Shooting, x: np.ndarray, y: np.ndarray) -> list[dict]:
    """The translation multipliers (exactly 1 for an invariant flow; for the half-period map G = R_x Q+ the mirror
    reverses the x translation: -1): |DP e_a - m e_a| / |e_a| for a = x, z by one difference each (the slit's
    kernel makes it grid-dependent)."""
    out = []
    sh.phase = "neutral: "
    for a, name in zip(AXES, "xz"):
        v = np.zeros(sh.shape)
        v[a] = 1.0
        m = -1.0 if (a == 0 and sh.pm.mirror is not None) else 1.0
        yp = sh._map(x + sh.eps * v.ravel(), f"translation {name}")
        dev = float(np.abs((yp - y) / sh.eps - m * v).max())
        out.append({"axis": name, "multiplier": m, "deviation": dev})
    return out


# --------------------------------------------------------------------------------------------------------------
# observables, output, continuation


def tilt_deg(x: np.ndarray) -> float:
    """The inclination (degrees) in the x-y plane of the longest principal axis of the nodes' gyration tensor,
    from +x towards +y, in (-90, 90]."""
    d = x[:2] - x[:2].mean(axis=1, keepdims=True)
    w, v = np.linalg.eigh(d @ d.T)
    ax = v[:, int(np.argmax(w))]
    a = math.degrees(math.atan2(ax[1], ax[0]))
    return a - 180.0 if a > 90.0 else (a + 180.0 if a <= -90.0 else a)


def observe(pm: PeriodMap, x: np.ndarray) -> tuple[dict, object]:
    """One plain period from the orbit state x with the loop's samples: the run summary of that period (its
    v/u~, Dy, volume change) and the state."""
    from softprop.core.loop import run
    from softprop.core.state import RunState, record_samples
    from softprop.core.summary import summarise

    st = RunState(t=0.0, x=np.ascontiguousarray(x, float).copy())
    st.strobe_x.append(float(st.x[0].mean()))
    record_samples(st, pm.loop, pm.waveform.period, 0.0, st.x, 0.0, st.x)
    st = run(pm.engine, pm.waveform, 1, pm.loop, state=st)
    s = summarise(model=pm.model, engine=pm.engine, params=pm.params, regime=pm.regime, state=st, periods=1,
                  volume_change=pm.volume_change(st.x))
    return s, st


def continuation_state(pm: PeriodMap, x: np.ndarray):
    """The run state at t = 0 holding the orbit (as :func:`softprop.core.loop.run` starts a run), for a checkpoint
    a plain run of the same configuration continues from."""
    from softprop.core.state import RunState, record_samples

    st = RunState(t=0.0, x=np.ascontiguousarray(x, float).copy())
    st.strobe_x.append(float(st.x[0].mean()))
    record_samples(st, pm.loop, pm.waveform.period, 0.0, st.x, 0.0, st.x)
    return st


#: the unit of each key of the orbit's JSON (as core/summary's per-key table): length, time, 1, or None
KEY_DIMENSIONS = {
    "schema_version": None, "model": None, "engine": None, "method": None, "params": None, "solver": None,
    "d0": "length", "t_R": "time", "C1": "1", "C2": "1", "chi": "1", "T1_over_tR": "1", "period": "time",
    "converged": None, "dx": "length", "dx_over_d0": "1", "dz_over_d0": "1", "residual_over_d0": "1",
    "residual_history": "1", "newton_steps": "1", "period_maps": "1", "start_periods": "1",
    "start_from": None, "start_run_periods": "1", "multiplier_maps": "1", "multipliers": {"real": "1", "imag": "1", "abs": "1", "phase": "rad"},
    "multiplier_bounds": "1", "neutral": {"axis": None, "multiplier": "1", "deviation": "1"}, "max_abs_multiplier": "1", "stable": None, "marginal": "1",
    "subspace_multipliers": {"real": "1", "imag": "1", "abs": "1", "phase": "rad"},
    "modes": {"translation": "1", "rotation": "1", "deformation": "1", "volume": "1", "antisymmetric_y": "1",
              "antisymmetric_z": "1"},
    "half_period": None, "half_step_over_d0": "1",
    "tolerances": {"orbit_tol": "1", "jvp_step": "1", "max_maps": "1", "krylov_dim": "1", "neutral_tol": "1",
                   "multiplier_products": "1"},
    "v_over_u": "1", "dy_over_d0": "1", "tilt_deg": "deg", "volume_change": "1", "plain_dx_over_d0": "1",
    "maps_computed": "1", "maps_replayed": "1", "continue": None, "wall_s": "s", "units": None, "provenance": None,
}


def units_of(walled: bool) -> dict:
    """The ``units`` block of the orbit's JSON (the summary's systems and symbols)."""
    from softprop.core.summary import UNIT_SYSTEMS, unit_string

    system = "softprop-lattice" if walled else "softprop-simulation"
    length, time_ = ("dx", "dt") if walled else ("L", "T")
    return {"system": system, "symbols": dict(UNIT_SYSTEMS[system]),
            "keys": {k: unit_string(d, length, time_) for k, d in KEY_DIMENSIONS.items()}}


def find_orbit(model: str, values: dict | None = None, out=None, log=None) -> dict:
    """Find the relative periodic orbit of ``model`` (run keys and orbit keys :data:`ORBIT_KEYS` in ``values``);
    the result dict (``softprop orbit --json``). With ``out`` every period map is stored there (a rerun replays
    them), and the result (``orbit.json``) and a checkpoint of the orbit state (``checkpoint.npz``, unless one is
    there already) are written."""
    from softprop.core.summary import provenance

    t_wall = time.perf_counter()
    opts, run_values = split_keys(values)
    pm = build(model, run_values, half_period=opts["half_period"] == "yes")
    pm.log = log
    out = Path(out) if out is not None else None
    if out is None:
        return _search(pm, opts, None, t_wall, provenance)
    from softprop.io.atomic import safe_mkdir
    from softprop.io.lock import folder_lock

    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        pm.cache_dir = safe_mkdir(out / MAPS)
        return _search(pm, opts, out, t_wall, provenance)


def start_state(pm: PeriodMap, folder: str) -> tuple[np.ndarray, int]:
    """(node positions (3, N), periods run) of the checkpoint in run folder ``folder``, a run of ``pm``'s
    configuration at any number of periods (its ``base_hash``); anything else is one ParameterError naming
    ``start_from``."""
    from softprop.core import writers as W
    from softprop.io import checkpoint as ckpt_io

    path = Path(folder) / W.CHECKPOINT
    if not path.is_file():
        raise ParameterError("start_from", f"must be a run folder with a {W.CHECKPOINT}, got {folder!r}")
    try:
        arrays, meta = ckpt_io.read(path, engine=pm.engine.name)
    except ValueError as e:
        raise ParameterError("start_from", f"{path}: {e}") from None
    if meta.get("base_hash") is None:
        raise ParameterError("start_from", f"{path} was written before run checkpoints named their configuration "
                                           "(no base_hash): rerun or extend it with this softprop first")
    if meta.get("base_hash") != ckpt_io.base_hash(pm.params):
        raise ParameterError("start_from", f"{path} is a run of another configuration (its parameters differ from "
                                           "this search's in more than the number of periods)")
    x = np.ascontiguousarray(arrays["x"], dtype=np.float64)
    if x.shape != (3, pm.engine.particle.n_beads):
        raise ParameterError("start_from", f"{path} holds {x.shape[1]} nodes, this configuration "
                                           f"{pm.engine.particle.n_beads}")
    return x, int(arrays["period"])


def _search(pm: PeriodMap, opts: dict, out, t_wall: float, provenance) -> dict:
    d0 = pm.d0
    start_run = 0
    if opts["start_from"]:
        # the period map is autonomous in the period's phase (t = 0 at a period start), so a run's state at any
        # period start is a start of the search
        x, start_run = start_state(pm, opts["start_from"])
    else:
        x = pm.engine.initial_positions()
    for p in range(opts["start_periods"]):
        x = pm(x, f"start {p + 1}/{opts['start_periods']}")
    sh = Shooting(pm, x, opts["jvp_step"], opts["max_maps"])
    if opts["solver"] == "hookstep":
        xs, y, r, hist, steps, converged = hookstep(sh, x, opts["orbit_tol"], opts["krylov_dim"],
                                                    opts["trust_radius"], opts["symmetry"])
        sh.mirrors = []  # the multipliers are the full map's: the symmetry-breaking modes included
    elif opts["solver"] == "newton_picard":
        xs, y, r, hist, steps, converged = newton_picard(sh, x, opts["orbit_tol"], opts["krylov_dim"],
                                                         opts["picard_rho"], opts["symmetry"])
        sh.mirrors = []
    else:
        solve = newton if opts["solver"] == "newton" else newton_scipy
        xs, y, r, hist, steps, converged = solve(sh, x, opts["orbit_tol"], opts["krylov_dim"])
    maps = sh.used
    xs = xs.reshape(sh.shape)
    disp = y.mean(axis=1) - sh.c0
    mults, mult_maps, neutral, bounds, modes, vectors = [], 0, [], None, None, None
    sh.budget = None
    if converged and opts["multipliers"] > 0:
        if opts["multiplier_products"] > 0:
            m, bounds, mult_maps, vectors = ritz_multipliers(sh, xs.ravel(), y, opts["multipliers"],
                                                             opts["multiplier_products"])
            bounds = [float(b) for b in bounds]
            faces = getattr(pm.engine.particle, "faces", None)
            modes = [mode_content(xs, vectors[:, i], d0, faces) for i in range(vectors.shape[1])]
        else:
            m, mult_maps = floquet(sh, xs.ravel(), y, opts["multipliers"])
        neutral = neutral_check(sh, xs.ravel(), y)
        mult_maps += len(neutral)
        mults = [{"real": float(z.real), "imag": float(z.imag), "abs": float(abs(z)),
                  "phase": float(np.angle(z))} for z in m]
    max_abs = max((q["abs"] for q in mults), default=None)
    # a multiplier within neutral_tol of the unit circle is a neutral mode of the linearisation beside the
    # projected translations (the rotation about the flow axis, a spherical capsule's material rotations): it
    # decides nothing at linear order; the orbit is stable when every other multiplier is inside the circle
    tol_n = opts["neutral_tol"]
    marginal = sum(1 for q in mults if abs(q["abs"] - 1.0) <= tol_n)
    stable = None if max_abs is None else bool(max_abs <= 1.0 + tol_n)
    summ, st_plain = observe(pm, xs)
    half = pm.mirror is not None
    if half:
        # the orbit's step is the plain period's from it (P = G^2 steps zero by construction only where the engine
        # is exactly mirror-equivariant); G's own step is reported beside it
        g_step = float(disp[0] / d0)
        disp = st_plain.x.mean(axis=1) - xs.mean(axis=1)
    res = {
        "schema_version": SCHEMA_VERSION, "model": pm.model, "engine": pm.engine.name, "method": pm.engine.method,
        "params": pm.params, "solver": opts["solver"],
        **{k: summ[k] for k in ("d0", "t_R", "C1", "C2", "chi", "T1_over_tR", "period")},
        "converged": bool(converged), "dx": float(disp[0]), "dx_over_d0": float(disp[0] / d0),
        "dz_over_d0": float(disp[2] / d0), "residual_over_d0": hist[-1], "residual_history": hist,
        "newton_steps": steps, "period_maps": maps, "start_periods": opts["start_periods"],
        "start_from": opts["start_from"] or None, "start_run_periods": start_run,
        "multiplier_maps": mult_maps, "multipliers": mults, "multiplier_bounds": bounds, "neutral": neutral,
        "modes": modes, "max_abs_multiplier": max_abs,
        "subspace_multipliers": None if sh.subspace is None else [
            {"real": float(z.real), "imag": float(z.imag), "abs": float(abs(z)), "phase": float(np.angle(z))}
            for z in sh.subspace],
        "stable": stable, "marginal": marginal if mults else None,
        "tolerances": {k: opts[k] for k in ("orbit_tol", "jvp_step", "max_maps", "krylov_dim", "neutral_tol",
                                            "multiplier_products")},
        "v_over_u": summ["v_over_u"], "dy_over_d0": summ["dy_over_d0"], "tilt_deg": tilt_deg(xs),
        "volume_change": summ["volume_change"], "plain_dx_over_d0": summ["dx_over_d0"],
        "half_period": half, "half_step_over_d0": g_step if half else None,
        "maps_computed": pm.computed, "maps_replayed": pm.replayed, "continue": None,
        "wall_s": time.perf_counter() - t_wall,
    }
    if out is not None:
        res["continue"] = write_outputs(pm, xs, res, out)
        write_modes(out, xs, vectors, mults)
    res["units"] = units_of(pm.walled)
    res["provenance"] = provenance()
    if out is not None:
        from softprop.io.atomic import write_text
        from softprop.io.summary import to_json

        write_text(out / RESULT, to_json(res))
    return res


def write_modes(out: Path, x: np.ndarray, vectors: np.ndarray | None, mults: list[dict]) -> None:
    """The Ritz vectors beside the result (:data:`MODES`: the maps keep the products, this the modes they span), or
    none: a search without them removes an earlier search's file, so that the folder's modes are its result's."""
    path = out / MODES
    if vectors is None:
        path.unlink(missing_ok=True)
        return
    from softprop.io.atomic import atomic_file

    buf = io.BytesIO()
    np.savez(buf, x=x, vectors=vectors.T.reshape(-1, *x.shape),
             multipliers=np.array([complex(q["real"], q["imag"]) for q in mults]))
    with atomic_file(path, "wb") as fh:
        fh.write(buf.getvalue())


def write_outputs(pm: PeriodMap, x: np.ndarray, res: dict, out: Path) -> str | None:
    """The orbit state as a checkpoint at period 0 of the model's configuration (``checkpoint.npz``), so that
    ``softprop run MODEL`` with the same run keys and ``--out`` continues from the orbit; not written over a
    checkpoint that is there already unless it is an earlier search's (period 0 of this configuration): a plain
    run's progress is never replaced. The note of what was written."""
    from softprop.core import writers as W
    from softprop.io import checkpoint as ckpt_io

    path = out / W.CHECKPOINT
    if path.exists() or ckpt_io.prev_path(path).exists():
        try:  # an earlier search's orbit state (period 0 of this configuration) is replaced; a run's progress not
            arrays, meta = ckpt_io.read(path, engine=pm.engine.name)
            ours = int(arrays["period"]) == 0 and meta.get("config_hash") == pm.config_hash
        except (ValueError, KeyError, OSError):
            ours = False
        if not ours:
            return f"{path} exists (not replaced): the orbit state is in the period map store only"
    st = continuation_state(pm, x)
    ckpt_io.save(path, W.checkpoint_arrays(st, pm.engine), config_hash=pm.config_hash, engine=pm.engine.name,
                 base_hash=ckpt_io.base_hash(pm.params))
    return str(path)
