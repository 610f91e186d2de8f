"""The maximum-range throw driven by the arm's muscles (``solve_muscle_throw``; the
torque-driven twin is ``study.ocp.throw``).

The same throw as ``study.ocp.throw`` (the ball folded into the hand, release at a free T,
quadratic-drag flight, the joint ranges after every RK substep, start at rest in theta0),
but the joints are driven by the 18 De Groote-Fregly muscles of a muscle set
(``arm3.muscles``): the controls are the excitations e_m in [0, 1], piecewise constant per
control interval (so they hold between the nodes by construction); the state is the arm's
(theta1..3 [rad], omega1..3 [rad/s]) followed by the muscle states (activations a_m [-],
and the tendon forces of compliant muscles). The joint torques are whatever the muscles
produce: force-length, force-velocity (no force at the maximal shortening velocity) and
the moment arms at the current posture. The start is relaxed: every activation at its
a_min (the ArmMuscles FMU's start values).

Tendon (``MuscleThrowProblem.tendon``): "rigid" (every tendon rigid, De Groote's rigid
formulation) or "as_set" (the file's compliant tendons, explicit formulation). The
explicit compliant tendon is stiff for explicit RK substeps at low activation (measured:
Jacobian eigenvalues to -3.5e3 1/s at a_min, against -7e2 1/s rigid; docs/ocp.md).

The objective is the landing distance minus ``effort_weight * int sum_m e_m^2 dt``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass

import arm3
import numpy as np
from arm3 import muscles as M
from arm3.dynamics import Coefficients, accelerations_with

from study.ocp import ball as B
from study.ocp import throw as TH
from study.ocp import transcription as O
from study.ocp.kernels import Plant

TENDONS = ("rigid", "as_set")


@dataclass(frozen=True)
class MuscleThrowProblem:
    """A muscle-driven maximum-range throw. ``throw``: the torque throw's problem (start
    posture, ranges, release interval, ball, flight; its torque bounds are not used);
    ``muscles``: the muscle set as it drives the arm (``with_tendon`` applied);
    ``effort_weight`` [m/s]: weight of int sum e^2 dt."""

    throw: TH.ThrowProblem
    muscles: M.MuscleSet
    effort_weight: float

    @property
    def ranges(self):
        return self.throw.ranges

    @property
    def nx(self) -> int:
        return 6 + self.muscles.n_states


def with_tendon(ms: M.MuscleSet, tendon: str) -> M.MuscleSet:
    """``ms`` as the throw uses it: ``tendon`` "rigid" makes every tendon rigid (the
    muscles keep every other parameter), "as_set" keeps the file's."""
    if tendon not in TENDONS:
        raise ValueError(f"tendon must be one of {TENDONS}, got {tendon!r}")
    if tendon == "as_set":
        return ms
    rigid = tuple(dataclasses.replace(m, tendon="rigid") for m in ms.muscles)
    return dataclasses.replace(ms, muscles=rigid, name=f"{ms.name}_rigid")


def set_digest(ms: M.MuscleSet) -> str:
    """A short hash of every number of the set's muscles (the compiled step's cache key)."""
    return hashlib.sha256(
        repr((ms.name, ms.convention, ms.facing, ms.muscles)).encode()
    ).hexdigest()[:12]


_PLANTS: dict[str, Plant] = {}


def muscle_plant(ms: M.MuscleSet, convention: str = arm3.HANGING) -> Plant:
    """The ``kernels.Plant`` of the arm driven by ``ms``: x = (theta1..3, omega1..3, the
    set's states), u = the n excitations [-], k = ``arm3.dynamics.coefficients`` of the arm
    (12,); rhs = (omega, the arm's accelerations under the muscles' joint torques, the
    muscle states' rates), both from the generated kernels (``accelerations_with``,
    ``arm3.muscles.muscle_dynamics_with``). One Plant object per set (the compiled step
    is cached per Plant)."""
    key = f"{set_digest(ms)}-{convention}"
    if key in _PLANTS:
        return _PLANTS[key]

    def rhs(x, u, k, ca):
        K = Coefficients(*(k[i] for i in range(12)))
        q, w = [x[i] for i in range(3)], [x[3 + i] for i in range(3)]
        xm = [x[6 + i] for i in range(ms.n_states)]
        e = [u[i] for i in range(ms.n)]
        xd, tau, _ = M.muscle_dynamics_with(ms, q, w, xm, e, M.casadi_functions(),
                                            convention=convention)  # fmt: skip
        return [*w, *accelerations_with(q, w, tau, K, ca.sin, ca.cos), *xd]

    plant = Plant(f"arm3_muscles_{key}", nx=6 + ms.n_states, nu=ms.n, nk=12, rhs=rhs)
    _PLANTS[key] = plant
    return plant


def start_state(prob: MuscleThrowProblem) -> np.ndarray:
    """The state at t = 0 (nx,): at rest in theta0, every activation at its a_min, every
    compliant tendon in isometric equilibrium (``arm3.muscles.equilibrium_state``)."""
    x0 = M.equilibrium_state(prob.muscles, prob.throw.theta0, convention=arm3.HANGING)
    return np.array([*prob.throw.theta0, 0.0, 0.0, 0.0, *x0])


def solve_muscle_throw(
    p: arm3.ArmParameters,
    prob: MuscleThrowProblem,
    mesh: O.Mesh,
    *,
    body: str = "adult",
    opts,
    guess=None,
    warm: bool = True,
    problem: str = "muscle throw",
    hessian: str = "exact",
    history: int = 6,
) -> O.OcpResult:
    """Maximum-range muscle-driven throw of the bare arm ``p`` (hanging; the ball is added
    here) on ``mesh``; see the module docstring. ``guess``: an OcpResult on the same N
    (warm start) or a ``transcription.Start``; None: ``muscle_start(prob, N, 0, 0)``.
    ``hessian``: "exact" or "limited-memory" (IPOPT's quasi-Newton; the compiled step then
    has first derivatives only; ``history``: its limited_memory_max_history)."""
    import casadi as ca

    N, nx = mesh.intervals, prob.nx
    loaded = B.carrying(p, prob.throw.ball)
    plant = muscle_plant(prob.muscles, p.convention)
    exact = hessian == "exact"
    tr = O.transcribe(plant, O.arm_constants(loaded), mesh, free_T=True, n_extra=1, hessian=exact)
    lay = tr.layout
    T = tr.w[lay.T]
    Xn, S = tr.shoot(T / N)
    g = [ca.reshape(tr.X[:, 1:] - Xn, -1, 1), TH._path(S)]
    lo, hi = zip(*prob.ranges)
    lbg = [np.zeros(nx * N), np.tile(lo, mesh.total_substeps)]
    ubg = [np.zeros(nx * N), np.tile(hi, mesh.total_substeps)]
    g_rel, lo_rel, hi_rel, x_land = TH._release_and_flight(tr, lay, p, prob.throw)
    obj = -x_land + prob.effort_weight * (T / N) * ca.sumsqr(tr.U)
    lbx, ubx = _bounds(prob, lay)
    if guess is None:
        guess = muscle_start(prob, N, 0, 0)
    w0 = TH._initial(prob.throw, p, lay, guess)
    lam = O.warm_multipliers(guess, mesh, nx * N, TH.N_PATH) if warm else None
    nlp = {"x": tr.w, "f": obj, "g": ca.vertcat(*g, *g_rel)}
    lbg = np.concatenate([*lbg, lo_rel])
    ubg = np.concatenate([*ubg, hi_rel])
    extra = (
        None
        if exact
        else {"hessian_approximation": "limited-memory", "limited_memory_max_history": history}
    )
    sol = O._solve(nlp, w0, lbx, ubx, lbg, ubg, opts, lam, extra)
    res = O.result(sol, lay, problem, p, body, mesh)
    res.quantities = TH.throw_quantities(res, p, prob.throw)
    return res


def _bounds(prob: MuscleThrowProblem, lay: O.Layout) -> tuple[np.ndarray, np.ndarray]:
    """The start state fixed, the activations within [a_min, 1] at every node, the
    excitations within [0, 1], the release interval and the flight time's range."""
    N, nx, ms = lay.N, lay.nx, prob.muscles
    lbx = np.full(lay.n, -np.inf)
    ubx = np.full(lay.n, np.inf)
    Xl = lbx[lay.x].reshape(N + 1, nx)
    Xu = ubx[lay.x].reshape(N + 1, nx)
    Xl[:, 6 : 6 + ms.n] = [m.min_activation for m in ms.muscles]
    Xu[:, 6 : 6 + ms.n] = 1.0
    Xl[0] = Xu[0] = start_state(prob)
    lbx[lay.x], ubx[lay.x] = Xl.ravel(), Xu.ravel()
    lbx[lay.u], ubx[lay.u] = 0.0, 1.0
    lbx[lay.T], ubx[lay.T] = prob.throw.release
    lbx[lay.extra], ubx[lay.extra] = TH.FLIGHT_TIME
    return lbx, ubx


def muscle_start(prob: MuscleThrowProblem, N: int, seed: int, index: int) -> O.Start:
    """Start ``index`` of a seeded multistart (``default_rng([seed, index])``): the arm's
    node states of ``throw.throw_start`` (index 0: at rest in theta0, T mid-interval;
    others: a cosine ramp to a random end posture, random T), excitations 0 (index 0) or
    one uniform draw in [0, 1] per muscle held over the movement, the activations at the
    steady state of those excitations (a_min + (1 - a_min) e)."""
    arm = TH.throw_start(prob.throw, N, seed, index)
    ms = prob.muscles
    if index == 0:
        e = np.zeros(ms.n)
    else:
        e = np.random.default_rng([seed, index, 1]).uniform(0.0, 1.0, ms.n)
    amin = np.array([m.min_activation for m in ms.muscles])
    a = amin + (1.0 - amin) * e
    x0 = start_state(prob)
    xm = np.tile(np.concatenate([a, x0[6 + ms.n :]]), (N + 1, 1))
    x = np.column_stack([arm.x, xm])
    x[0] = x0
    return O.Start(x, np.tile(e, (N, 1)), arm.T)


def muscle_rhs(ms: M.MuscleSet, p: arm3.ArmParameters):
    """The plain-float right-hand side ``rhs(t, y, e) -> dy/dt`` of the arm ``p`` (a carried
    ball included) driven by ``ms`` (y (nx,), e (n,) excitations), from ``arm3.make_rhs``
    and ``arm3.muscles.dynamics``: the independent form of ``muscle_plant`` (no CasADi)."""
    arm = arm3.make_rhs(p)
    n6 = 6

    def rhs(_t, y, e):
        xd, tau, _ = M.dynamics(ms, y[:3], y[3:6], y[n6:], e, convention=p.convention)
        return (*arm(0.0, y[:n6], tau), *xd)

    return rhs


def forces_at(ms: M.MuscleSet, p: arm3.ArmParameters, y: np.ndarray, e: np.ndarray):
    """(tau (M, 3) [N m], F (M, n) [N]) of states y (M, nx) under excitations e (M, n)."""
    taus, fs = [], []
    for yi, ei in zip(y, e):
        _, tau, F = M.dynamics(ms, yi[:3], yi[3:6], yi[6:], ei, convention=p.convention)
        taus.append(tau)
        fs.append(F)
    return np.array(taus), np.array(fs)


def release_outcome(x, p: arm3.ArmParameters, prob: MuscleThrowProblem):
    """(ball speed [m/s], range [m]) of a release at state x (the arm's six first)."""
    return TH.release_outcome(np.asarray(x)[:6], p, prob.throw)


def state_at(res: O.OcpResult, p, prob: MuscleThrowProblem, t: float, tol: float):
    """The full state (nx,) at time t [s] under ``res``'s excitations (``p``: the loaded arm),
    DOP853 from the last node at or before t; after T the last excitation is held."""
    from scipy.integrate import solve_ivp

    N = res.mesh.intervals
    h = res.T / N
    k = min(max(int(math.floor(t / h + 1e-12)), 0), N)
    if k * h == t:
        return np.array(res.x[k], dtype=float)
    e = tuple(float(v) for v in res.u[min(k, N - 1)])
    rhs = muscle_rhs(prob.muscles, p)
    sol = solve_ivp(lambda _t, z: rhs(_t, z, e), (k * h, t), res.x[k], method="DOP853",
                    rtol=tol, atol=tol)  # fmt: skip
    return sol.y[:, -1]


def release_sensitivity(res, p, prob: MuscleThrowProblem, offsets, tol: float) -> list[dict]:
    """``throw.release_sensitivity`` for the muscle-driven throw: the ball released at T + dT
    along the same movement, per signed offset."""
    v0, r0 = release_outcome(res.x[-1], p, prob)
    rows = []
    for dt in sorted([-d for d in offsets] + list(offsets)):
        v, r = release_outcome(state_at(res, p, prob, res.T + dt, tol), p, prob)
        rows.append({"problem": res.problem, "body": res.body, "offset": dt, "release_speed": v,
                     "range": r, "range_loss": r0 - r, "range_at_T": r0})  # fmt: skip
    return rows


def casadi_rhs(ms: M.MuscleSet, p: arm3.ArmParameters):
    """``muscle_plant``'s right-hand side as a numeric function ``rhs(t, y, e) -> dy/dt``
    (a CasADi SX Function of the arm ``p``: ~30x faster than ``muscle_rhs``, whose numbers
    it equals to rounding, tests/study/ocp/test_muscle_throw.py)."""
    import casadi as ca

    plant = muscle_plant(ms, p.convention)
    x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
    k = ca.DM(O.arm_constants(p))
    f = ca.Function("f", [x, u], [ca.vertcat(*plant.rhs(x, u, k, ca))])

    def rhs(_t, y, e):
        return np.asarray(f(y, e)).ravel()

    return rhs


@dataclass(frozen=True)
class MuscleDense:
    """The dense solution of a muscle-driven result: t (M,) [s]; x (M, nx) states; e (M, n)
    the excitation held at each sample; tau (M, 3) [N m] the muscles' joint torques; F (M, n)
    [N] the musculotendon forces. ``arm`` is the ``study.ocp.dense.Dense`` view (arm state,
    joint torques) that ``dense.violations`` and ``dense.peaks`` read."""

    t: np.ndarray
    x: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    F: np.ndarray

    @property
    def arm(self):
        from study.ocp.dense import Dense

        return Dense(self.t, self.x[:, :6], self.tau)

    def activations(self, n: int) -> np.ndarray:
        return self.x[:, 6 : 6 + n]


def dense_solution(res, p, prob: MuscleThrowProblem, *, spacing: float, tol: float):
    """Every control interval of ``res`` re-integrated from its node under its excitations
    by scipy DOP853 (rtol = atol = ``tol``; ``casadi_rhs`` of the loaded arm ``p``),
    sampled at <= ``spacing`` [s] (``study.ocp.dense.dense_solution``'s grid), with the
    muscles' torques and forces at every sample."""
    from scipy.integrate import solve_ivp

    from study.ocp.dense import DENSE_INTEGRATOR

    rhs = casadi_rhs(prob.muscles, p)
    N = res.mesh.intervals
    h = res.T / N
    pieces = max(1, math.ceil(h / spacing - 1e-9))
    ts, xs, es = [], [], []
    for k in range(N):
        e = np.asarray(res.u[k], dtype=float)
        t0, t1 = k * h, (k + 1) * h
        sol = solve_ivp(lambda t, z, e=e: rhs(t, z, e), (t0, t1), res.x[k],
                        method=DENSE_INTEGRATOR, rtol=tol, atol=tol, dense_output=True)  # fmt: skip
        tk = np.linspace(t0, t1, pieces + 1)
        if k < N - 1:
            tk = tk[:-1]
        ts.append(tk)
        xs.append(sol.sol(tk).T)
        es.append(np.tile(e, (len(tk), 1)))
    x, e = np.vstack(xs), np.vstack(es)
    tau, F = forces_at(prob.muscles, p, x, e)
    return MuscleDense(np.concatenate(ts), x, e, tau, F)


def activation_violation(d: MuscleDense, ms: M.MuscleSet) -> float:
    """The largest excess [-] of a dense activation beyond [a_min, 1] (0 inside)."""
    a = d.activations(ms.n)
    lo = np.array([m.min_activation for m in ms.muscles])
    return float(max(0.0, (lo - a).max(), (a - 1.0).max()))


def reintegrate(res, p, prob: MuscleThrowProblem, *, tol: float) -> np.ndarray:
    """The state at T (nx,) of one continuous scipy DOP853 run (rtol = atol = ``tol``) from
    the start under ``res``'s excitations, node to node without resetting: the check of the
    transcription's own integration error (``casadi_rhs`` of the loaded arm ``p``)."""
    from scipy.integrate import solve_ivp

    rhs = casadi_rhs(prob.muscles, p)
    y = np.array(res.x[0], dtype=float)
    for k in range(res.mesh.intervals):
        e = np.asarray(res.u[k], dtype=float)
        sol = solve_ivp(lambda t, z, e=e: rhs(t, z, e), (res.t[k], res.t[k + 1]), y,
                        method="DOP853", rtol=tol, atol=tol)  # fmt: skip
        y = sol.y[:, -1]
    return y
