"""The butterfly's models for the equation-level check (:mod:`crossval.core.equations`).

``model1``                the reduced Lagrangian, x = [theta, beta, theta', beta'] (rolling on
                          the centre path: ball spin theta' + s_p'(beta) beta' / rho)
``model1:outline-rule``   the same with the other public variant's rolling term
                          (spin theta' + |c'(beta)| beta' / rho): deliberately wrong
``model2``                the thesis's excess coordinates, x = [theta, x_b, z_b, phi_b, beta,
                          rates]; independent speeds (theta', beta'), the others from G q' = 0

Each model's state map puts the ball where the model says it is, spinning as the model says
(its own rolling rule), on the exact outline; MuJoCo's plates are the capsule chains of the
MJCF.  The maps' Jacobians and velocity-product terms are in closed form: for model 1 the
derivation's ball-centre Jacobian and convective acceleration (``reduced.compiled``) and the
spin's ``k'(beta) beta'^2`` (k the rolling rule's spin per unit beta'); for model 2 its rates
themselves, the dependent ones' rates at held (theta', beta') from the differentiated
constraints ``G_dep q''_dep = -G' q'``.  The
outline-rule model's dynamics are those of its own (wrong) constraint, projected
consistently: its defect is kinematic, the contact slip MuJoCo's contact rows see, which the
check must name (and nothing in the dynamics).

The right-hand sides are the generated modules' own text run as plain Python state by state
(:func:`analytic.butterfly.generated.python_rhs`) and their arithmetic over arrays
(:mod:`analytic.butterfly.rows`), compared with each other by the check: the check loads no
numba.
"""
from __future__ import annotations

from functools import partial

import numpy as np

from analytic.butterfly import excess, generated, reduced, rows
from analytic.held.rows import as_rows
from crossval.core.equations import (EquationModel, EquationSpec, ExpectedDefect, ExpectedTerm,
                                     Sample, TwinMap, evenly)
from crossval.core.mjcf import load_model
from crossval.core.records import Tolerance

from .scenarios import CHANNEL
from .twin import Twin

#: the random states' box: both angles over a full turn, rates [rad/s], motor torque [N m]
RATE, TORQUE = 5.0, 0.05
BOX = ("the frame angle and the contact point anywhere on the outline (both over a full turn: "
       "the rolling equations hold on the whole outline), frame and contact-point rates within "
       "+-5 rad/s and motor torques within +-0.05 N m (the rolling scenarios stay within 3 rad/s "
       "and 0.02 N m)")
#: MuJoCo's plates are capsule chains: a ball on the exact outline is off touching them by the
#: chord ripple (up to 6.2e-7 m, measured in notes/butterfly.md), its neighbours' capsules by
#: more than 1.5e-6 m
CONTACT_DISTANCE = 1e-6
KINEMATIC = Tolerance(1e-12, "rounding, once the capsule chain's facets are allowed for: "
                             "MuJoCo's contact point is off the ideal one by the depth and by up "
                             "to the facet offset (the contact rows' allowance)")


#: model 2 is checked with its Baumgarte rate at zero [1/s]: on the constraint manifold the
#: stabilization terms (2 alpha G q' + alpha^2 Phi) vanish identically, they are the integrator's
#: device, not the equations; at the runs' 200 1/s they would only amplify the rounding of Phi
#: (~1e-17 m x alpha^2 = 4e-13 m/s^2, measured as 1.5e-12 of the beta equation's scale)
BAUMGARTE = 0.0


def facet_offset(model, params) -> float:
    """[m] The largest distance along the edge between MuJoCo's contact point on a capsule chain
    and the exact outline's: rho' times half the largest turn between neighbouring capsules."""
    from .mjcf_geometry import capsule_axes
    A, B, _ = capsule_axes(model, params)
    d = B - A
    a = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * (np.roll(a, -1) - a))))
    return float(params.vertex_arc_radius * np.sin(turn.max() / 2.0))


def _draw(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    theta, beta = rng.uniform(-np.pi, np.pi, 2)
    rates = rng.uniform(-RATE, RATE, 2)
    return np.array([theta, beta, *rates]), rng.uniform(-TORQUE, TORQUE, 1)


def _reduced_draw(rng):
    x, tau = _draw(rng)
    return Sample(0.0, x, tau)


def _uniforms(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` successive :func:`_draw` at once: the same five uniform numbers per state, in
    order (the same states bit for bit): columns theta, beta, theta', beta', tau."""
    high = np.array([np.pi, np.pi, RATE, RATE, TORQUE])
    return rng.uniform(-high, high, (n, 5))


def _reduced_draw_many(rng, n: int) -> list[Sample]:
    u = _uniforms(rng, n)
    return [Sample(0.0, u[k, :4].copy(), u[k, 4:].copy()) for k in range(n)]


def _excess_draw_many(params, rng, n: int) -> list[Sample]:
    """:func:`_excess_draw` ``n`` times: :func:`analytic.butterfly.excess.consistent_state`'s
    arithmetic, its Fourier sum over all betas at once and its 3x3 solves batched (the same
    values bit for bit: each element and each solve as alone)."""
    u = _uniforms(rng, n)
    fG, _, fP = excess.compiled()
    pv = params.vector()
    theta, beta = u[:, 0], u[:, 1]
    phi = theta + params.outline.centre_path_arc_length(beta) / params.rho
    X = np.zeros((n, 10))
    X[:, 0], X[:, 3], X[:, 4], X[:, 5], X[:, 9] = theta, phi, beta, u[:, 2], u[:, 3]
    G = np.empty((n, 3, 5))
    rhs = np.empty((n, 3))
    for k in range(n):
        X[k, 1], X[k, 2], _, _ = fP(theta[k], beta[k], *pv)
        G[k] = np.array(fG(*X[k], *pv)).reshape(3, 5)
        rhs[k] = -G[k][:, [0, 4]] @ u[k, 2:4]
    X[:, 6:9] = np.linalg.solve(G[:, :, 1:4], rhs[:, :, None])[:, :, 0]
    return [Sample(0.0, X[k].copy(), u[k, 4:].copy()) for k in range(n)]


def _excess_draw(params, rng):
    x, tau = _draw(rng)
    return Sample(0.0, excess.consistent_state(params, *x), tau)


def _along(to_state, ref, n: int) -> list[Sample]:
    """``n`` states of the reference run (model 1), each with the torque held from it."""
    X, U = ref["state"], ref.inputs[CHANNEL]
    return [Sample(float(ref.time[i]), to_state(X[i]), np.array([U[min(i, len(U) - 1)]]))
            for i in evenly(len(X), n)]


def _rhs(rhs, p, n, t, x, tau):
    out = np.empty(n)
    rhs(float(t), np.ascontiguousarray(x, float), np.ascontiguousarray(tau, float), p, out)
    return out


def _rhs_many(rows_fn, p, T, X, TAU):
    return rows_fn(T, X, TAU, p)


def _reduced_mass(mh, pv, t, x, tau):
    m00, m01, m11, _, _ = mh(x[0], x[1], x[2], x[3], *pv)
    return np.array([[m00, m01], [m01, m11]])


def _spin_rate(params, variant: str, beta):
    """The model's rolling rule: ball spin per unit beta' (its own term, rad per rad)."""
    o = params.outline
    speed = o.centre_path_speed(beta) if variant == "centre" else o.outline_speed(beta)
    return float(speed) / params.rho


def _spin_angle(params, variant: str, beta):
    o = params.outline
    arc = o.centre_path_arc_length(beta) if variant == "centre" else o.outline_arc_length(beta)
    return float(arc) / params.rho


class _Layout:
    """Where the frame hinge and the ball's free joint live in the twin (dof and qpos addresses)."""

    def __init__(self, twin: Twin):
        m = twin.model
        self.qa, self.va = int(m.jnt_qposadr[twin.hinge]), int(m.jnt_dofadr[twin.hinge])
        self.qb, self.vb = int(m.jnt_qposadr[twin.free]), int(m.jnt_dofadr[twin.free])
        self.nv, self.act, self.gear = m.nv, twin.actuator, twin.gear
        # rows of the rates (theta', x', z', spin) in qvel
        self.rows = [self.va, self.vb, self.vb + 2, self.vb + 4]

    def write(self, data, qpos4, rates4, tau) -> None:
        """qpos from (theta, x, z, phi), qvel from (theta', x', z', spin), ctrl from tau."""
        theta, x, z, phi = qpos4
        data.qpos[self.qa] = theta
        data.qpos[self.qb:self.qb + 7] = (x, 0.0, z, np.cos(phi / 2), 0.0, np.sin(phi / 2), 0.0)
        data.qvel[self.rows] = rates4
        data.ctrl[self.act] = tau[0] / self.gear

    def spread(self, rows4: np.ndarray) -> np.ndarray:
        """(4, n) rows of (theta', x', z', spin) to (nv, n)."""
        out = np.zeros((self.nv,) + rows4.shape[1:])
        out[self.rows] = rows4
        return out

    def write_many(self, model, qpos4, rates4: np.ndarray, tau: np.ndarray) -> dict:
        """:meth:`write` at N states: ``qpos4`` four (N,) arrays, ``rates4`` (N, 4), ``tau``
        (N, 1): the fields ``put_many`` returns."""
        theta, x, z, phi = qpos4
        qpos = np.tile(model.qpos0, (len(theta), 1))
        qpos[:, self.qa] = theta
        qpos[:, self.qb], qpos[:, self.qb + 1], qpos[:, self.qb + 2] = x, 0.0, z
        qpos[:, self.qb + 3], qpos[:, self.qb + 4] = np.cos(phi / 2), 0.0
        qpos[:, self.qb + 5], qpos[:, self.qb + 6] = np.sin(phi / 2), 0.0
        ctrl = np.zeros((len(theta), model.nu))
        ctrl[:, self.act] = tau[:, 0] / self.gear
        return {"qpos": qpos, "qvel": self.spread_many(rates4), "ctrl": ctrl}

    def spread_many(self, rows4: np.ndarray) -> np.ndarray:
        """:meth:`spread` at N states: (N, 4, ...) to (N, nv, ...)."""
        out = np.zeros((len(rows4), self.nv) + rows4.shape[2:])
        out[:, self.rows] = rows4
        return out


def _distinct(f, beta: np.ndarray) -> np.ndarray:
    """``f(beta)`` of an elementwise ``f`` (the outline's Fourier sums), evaluated once per
    distinct value: a sample and the states derived from it share their beta."""
    beta = np.ascontiguousarray(beta, float)
    _, first, inverse = np.unique(beta.view(np.uint64), return_index=True,
                                  return_inverse=True)      # bit for bit: -0.0 is not 0.0
    return np.asarray(f(beta[first]))[inverse.ravel()]


class _Reduced:
    """Model 1's map (ball on the exact centre path, spinning by the rolling rule ``variant``)."""

    def __init__(self, layout: _Layout, params, variant: str):
        self.lay, self.params, self.variant = layout, params, variant
        self.out = reduced.compiled(variant)[1]
        self._out_rows = as_rows(self.out)
        self.pv = params.vector()
        o, rho = params.outline, params.rho
        self.k = (lambda b: o.centre_path_speed(b) / rho) if variant == "centre" else (
            lambda b: o.outline_speed(b) / rho)
        self.dk = (lambda b: o.centre_path_speed_rate(b) / rho) if variant == "centre" else (
            lambda b: o.outline_speed_rate(b) / rho)
        self.arc = (o.centre_path_arc_length if variant == "centre" else o.outline_arc_length)
        #: the rolling rule's arc and rate at the last beta (the structured states of one sample
        #: share their configuration: the Fourier sums run once for them)
        self._beta, self._arc_k = None, None

    def _at(self, beta: float) -> tuple[float, float]:
        if beta != self._beta:
            self._beta, self._arc_k = beta, (float(self.arc(beta)), float(self.k(beta)))
        return self._arc_k

    def _J4(self, x) -> tuple[np.ndarray, tuple]:
        o = self.out(x[0], x[1], x[2], x[3], *self.pv)
        _, _, _, _, _, _, j00, j01, j10, j11, _, _ = o
        return np.array([[1.0, 0.0], [j00, j01], [j10, j11], [1.0, self._at(x[1])[1]]]), o

    def put(self, model, data, t, x, tau) -> None:
        J4, o = self._J4(x)
        phi = x[0] + self._at(x[1])[0] / self.params.rho
        self.lay.write(data, (x[0], o[0], o[1], phi), J4 @ x[2:4], tau)

    def jacobian(self, t, x, tau) -> np.ndarray:
        return self.lay.spread(self._J4(x)[0])

    def drift(self, t, x, tau, xdot) -> np.ndarray:
        o = self.out(x[0], x[1], x[2], x[3], *self.pv)
        return self.lay.spread(np.array([0.0, o[4], o[5], self.dk(x[1]) * x[3] ** 2]))

    # -- the same at N states at once (the generated code and the outline's sums on arrays) --
    def _J4_many(self, X) -> tuple[np.ndarray, np.ndarray]:
        o = self._out_rows(*X[:, :4].T, *self.pv)
        J4 = np.zeros((len(X), 4, 2))
        J4[:, 0, 0] = J4[:, 3, 0] = 1.0
        J4[:, 1, 0], J4[:, 1, 1], J4[:, 2, 0], J4[:, 2, 1] = o[:, 6], o[:, 7], o[:, 8], o[:, 9]
        J4[:, 3, 1] = _distinct(self.k, X[:, 1])
        return J4, o

    def put_many(self, model, T, X, TAU) -> dict:
        J4, o = self._J4_many(X)
        phi = X[:, 0] + _distinct(self.arc, X[:, 1]) / self.params.rho
        rates = np.einsum("kij,kj->ki", J4, X[:, 2:4])
        return self.lay.write_many(model, (X[:, 0], o[:, 0], o[:, 1], phi), rates, TAU)

    def jacobian_many(self, T, X, TAU) -> np.ndarray:
        return self.lay.spread_many(self._J4_many(X)[0])

    def drift_many(self, T, X, TAU, XDOT) -> np.ndarray:
        o = self._out_rows(*X[:, :4].T, *self.pv)
        rows = np.column_stack([np.zeros(len(X)), o[:, 4], o[:, 5],
                                _distinct(self.dk, X[:, 1]) * X[:, 3] ** 2])
        return self.lay.spread_many(rows)


class _Excess:
    """Model 2's map: its coordinates and rates as they are."""

    def __init__(self, layout: _Layout, params):
        self.lay, self.params = layout, params
        self.G, self.Gd, P = excess.compiled()
        self._G_rows, self._Gd_rows, self._P_rows = (as_rows(f) for f in (self.G, self.Gd, P))
        self.pv = params.vector()

    def put(self, model, data, t, x, tau) -> None:
        self.lay.write(data, (x[0], x[1], x[2], x[3]), (x[5], x[6], x[7], x[8]), tau)

    def _null(self, x) -> np.ndarray:
        G = np.array(self.G(*x, *self.pv)).reshape(3, 5)
        N = np.zeros((5, 2))
        N[0, 0] = N[4, 1] = 1.0
        N[1:4] = np.linalg.solve(G[:, 1:4], -G[:, [0, 4]])
        return N, G

    def jacobian(self, t, x, tau) -> np.ndarray:
        return self.lay.spread(self._null(x)[0][:4])

    def drift(self, t, x, tau, xdot) -> np.ndarray:
        _, G = self._null(x)
        dep = np.linalg.solve(G[:, 1:4], -np.array(self.Gd(*x, *self.pv)))
        return self.lay.spread(np.array([0.0, *dep]))

    # -- the same at N states at once --------------------------------------------------------
    def put_many(self, model, T, X, TAU) -> dict:
        return self.lay.write_many(model, tuple(X[:, 0:4].T), X[:, 5:9], TAU)

    def null_many(self, X) -> tuple[np.ndarray, np.ndarray]:
        G = self._G_rows(*X.T, *self.pv).reshape(len(X), 3, 5)
        N = np.zeros((len(X), 5, 2))
        N[:, 0, 0] = N[:, 4, 1] = 1.0
        N[:, 1:4] = np.linalg.solve(G[:, :, 1:4], -G[:, :, [0, 4]])
        return N, G

    def jacobian_many(self, T, X, TAU) -> np.ndarray:
        return self.lay.spread_many(self.null_many(X)[0][:, :4])

    def drift_many(self, T, X, TAU, XDOT) -> np.ndarray:
        _, G = self.null_many(X)
        dep = np.linalg.solve(G[:, :, 1:4], -self._Gd_rows(*X.T, *self.pv)[:, :, None])[:, :, 0]
        return self.lay.spread_many(np.column_stack([np.zeros(len(X)), dep]))

    def with_speeds_many(self, X, U) -> np.ndarray:
        """:func:`_excess_rates` at N states: the positions kept, (theta', beta') = U and the
        other rates from G q' = 0 (:func:`analytic.butterfly.excess.consistent_state`)."""
        theta, beta = X[:, 0], X[:, 4]
        P = self._P_rows(theta, beta, *self.pv)
        out = np.zeros_like(X)
        out[:, 0], out[:, 1], out[:, 2] = theta, P[:, 0], P[:, 1]
        out[:, 3], out[:, 4] = X[:, 3], beta
        out[:, 5], out[:, 9] = U[:, 0], U[:, 1]
        G = self._G_rows(*out.T, *self.pv).reshape(len(X), 3, 5)
        rhs = -np.einsum("kij,kj->ki", G[:, :, [0, 4]], U)
        out[:, 6:9] = np.linalg.solve(G[:, :, 1:4], rhs[:, :, None])[:, :, 0]
        return out


def _excess_rates(params, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Model 2's state with (theta', beta') = u and the other rates from G q' = 0."""
    return excess.consistent_state(params, x[0], x[4], u[0], u[1], phi0=x[3])


def _excess_mass(excess_map, params, t, x, tau):
    """N^T diag(J_f, m, m, J_b, 0) N, N = d q' / d (theta', beta') on the constraints: the
    model's own inertia in its independent speeds."""
    N, _ = excess_map._null(x)
    M = np.diag([params.frame_inertia, params.ball_mass, params.ball_mass, params.ball_inertia, 0.0])
    return N.T @ M @ N


def _excess_mass_many(excess_map, params, T, X, TAU):
    """:func:`_excess_mass` at every row."""
    N, _ = excess_map.null_many(X)
    M = np.diag([params.frame_inertia, params.ball_mass, params.ball_mass, params.ball_inertia,
                 0.0])
    return np.swapaxes(N, 1, 2) @ M @ N


def _reduced_mass_many(mh_rows, pv, T, X, TAU):
    m = mh_rows(*X[:, :4].T, *pv)
    return np.stack([m[:, 0], m[:, 1], m[:, 1], m[:, 2]], axis=1).reshape(-1, 2, 2)


def _twin(path, m, offset: float) -> TwinMap:
    return TwinMap("mujoco", path, m.put, jacobian=m.jacobian, drift=m.drift,
                   kinematic_tolerance=KINEMATIC, contact_distance=CONTACT_DISTANCE,
                   contact_offset=offset, put_many=m.put_many, jacobian_many=m.jacobian_many,
                   drift_many=m.drift_many)


def spec(params, paths, references) -> EquationSpec:
    """Models 1, 1 with the outline rule, and 2, against the first twin."""
    path = paths[0]
    twin = Twin(load_model(path), params, path)
    offset = facet_offset(twin.model, params)
    layout = _Layout(twin)
    mh, _ = reduced.compiled("centre")
    mh_o, _ = reduced.compiled("outline")
    pv = params.vector()
    speeds, units = ("theta", "beta"), ("rad/s", "rad/s")
    notes = {"theta": "frame angle", "beta": "outline angle of the contact point"}
    models = []
    for variant, label, m in (("centre", "model1", mh), ("outline", "model1:outline-rule", mh_o)):
        expected = None if variant == "centre" else ExpectedDefect(
            (ExpectedTerm("constraints", "kinematics", "*"),),
            "the model's rolling term is the outline's arc length |c'| instead of the centre "
            "path's s_p' = |c'| + rho gamma' (the other public variant): its ball spins at a "
            "rate MuJoCo's contacts do not allow")
        rhs, p = generated.python_rhs(f"model1_{variant}"), reduced.parameter_vector(params)
        models.append(EquationModel(
            label, speeds, units, (2, 3), (CHANNEL,), partial(_rhs, rhs, p, 4),
            (_twin(path, _Reduced(layout, params, variant), offset),), _reduced_draw,
            partial(_along, np.asarray), mass_matrix=partial(_reduced_mass, m, pv),
            expected=expected, description=f"model 1, {variant} rolling rule",
            equation_notes=notes, mass_matrix_many=partial(_reduced_mass_many, as_rows(m), pv),
            rhs_many=partial(_rhs_many, rows.model1_rows(variant), p),
            draw_many=_reduced_draw_many))
    ex = _Excess(layout, params)
    rhs, p = generated.python_rhs("model2"), excess.parameter_vector(params, BAUMGARTE)
    models.append(EquationModel(
        "model2", speeds, units, (5, 9), (CHANNEL,), partial(_rhs, rhs, p, 10),
        (_twin(path, ex, offset),), partial(_excess_draw, params),
        partial(_along, lambda s: excess.consistent_state(params, *s)),
        mass_matrix=partial(_excess_mass, ex, params), with_speeds=partial(_excess_rates, params),
        description="model 2, excess coordinates with multipliers", equation_notes=notes,
        with_speeds_many=ex.with_speeds_many, rhs_many=partial(_rhs_many, rows.model2_rows(), p),
        draw_many=partial(_excess_draw_many, params),
        mass_matrix_many=partial(_excess_mass_many, ex, params)))
    return EquationSpec(tuple(models), BOX)
