"""Optimal movements of the arm: CasADi direct multiple shooting over the generated dynamics.

Transcription (one for every problem). The horizon [0, T] is split into N equal control
intervals of length h = T / N; the controls u (joint torques [N m], or muscle excitations
[-]) are constant on each (the FMU's input semantics: an input is held over a
communication step, so replaying the controls on the communication grid h reproduces the
problem exactly). The state at every node, x_k (nx,), is a decision variable; the
continuity constraints x_{k+1} = Phi_h(x_k, u_k) use ``mesh.substeps[k]`` fixed steps of
an explicit Runge-Kutta scheme (``Mesh.scheme``: classical RK4, or the order-8 propagator
of DOP853) of a ``Plant`` (``study.ocp.kernels``: the arm's ``accelerations_with`` with
``casadi.sin``/``casadi.cos``, the generated equations, damping included; nothing is
retyped here), compiled to C. The substeps per interval are the mesh refinement knob (the
integration error falls as h_sub^4 or h_sub^8); ``local_errors`` measures each interval's
defect and ``refined_mesh`` turns the defects into the next mesh (``study.ocp.runs.refine``
drives it).

**Path constraints hold between the nodes**: they are imposed on the state after *every*
substep (not only at the nodes), so their spacing is h / substeps; ``study.ocp.dense``
then checks them on the re-integrated solution at 1 ms or finer.

Problems: ``solve_reach`` here (from theta0 at rest to thetaf at rest in tf, minimising
int |tau|^2 dt), the throws in ``study.ocp.throw``.

IPOPT (bundled with CasADi) runs with the pinned options of ``ocp.ipopt`` and one thread
(``OMP_NUM_THREADS`` is set to 1 before CasADi loads MUMPS); a failure is a result with
``status`` "failed" and IPOPT's return status as ``message``. The independent checks:
``reintegrate`` (scipy DOP853 over each interval) and ``local_errors`` (the compiled
per-member DOPRI5 of ``arm3.integrators.members``).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import arm3
import numpy as np
from arm3.dynamics import Coefficients, accelerations_with, coefficients
from arm3.integrators import DOPRI5

from study.ocp.kernels import ORDER, SCHEME_NAMES, Plant, compiled_step, tableau
from study.params.ocp import SCHEMES, IpoptSettings

os.environ.setdefault("OMP_NUM_THREADS", "1")  # MUMPS/BLAS threads: determinism

__all__ = ["ORDER", "SCHEME_NAMES", "tableau"]

# IPOPT's warm start from a previous primal-dual optimum (pinned like every other option):
# start close to the central path with a small barrier parameter.
WARM_START = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9,
    "ipopt.warm_start_slack_bound_push": 1e-9,
    "ipopt.warm_start_slack_bound_frac": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "ipopt.mu_init": 1e-6,
}
REINTEGRATION = "DOP853"  # scipy's method of ``reintegrate``
DEFECT_INTEGRATOR = DOPRI5.name.upper()  # arm3.integrators.members, of ``local_errors``


def _arm_rhs(x, u, k, ca):
    K = Coefficients(*(k[i] for i in range(12)))
    q, w, tau = (x[0], x[1], x[2]), (x[3], x[4], x[5]), (u[0], u[1], u[2])
    return [x[3], x[4], x[5], *accelerations_with(q, w, tau, K, ca.sin, ca.cos)]


ARM = Plant("arm3", nx=6, nu=3, nk=12, rhs=_arm_rhs)
"""The torque-driven arm: x = (theta1..3 [rad], omega1..3 [rad/s]), u = tau1..3 [N m],
k = ``arm3.dynamics.coefficients(p)`` (``COEFFICIENT_NAMES`` order)."""


def arm_constants(p: arm3.ArmParameters) -> np.ndarray:
    """The ``ARM`` plant's constant vector k (12,) of body ``p``."""
    return np.array(coefficients(p).values(), dtype=float)


@dataclass(frozen=True)
class Mesh:
    """N control intervals; interval k is integrated with ``substeps[k]`` fixed steps of
    ``scheme`` (``study.ocp.kernels.tableau``). ``substeps`` may be one int for every
    interval; it is stored as an (N,) tuple. The control grid (and so the FMU's
    communication grid) stays uniform: only the integration inside an interval is refined."""

    intervals: int
    substeps: int | tuple[int, ...]
    scheme: str = "rk4"

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"Mesh.scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.intervals < 1:
            raise ValueError(f"Mesh.intervals must be >= 1, got {self.intervals!r}")
        s = self.substeps
        s = (int(s),) * self.intervals if np.ndim(s) == 0 else tuple(int(v) for v in s)
        if len(s) != self.intervals or min(s) < 1:
            raise ValueError(
                f"Mesh.substeps must be >= 1, one per interval ({self.intervals}), got {s!r}"
            )
        object.__setattr__(self, "substeps", s)

    @property
    def order(self) -> int:
        """The scheme's order of accuracy (global error ~ h_sub^order)."""
        return ORDER[self.scheme]

    @property
    def total_substeps(self) -> int:
        return sum(self.substeps)


@dataclass(frozen=True)
class ReachProblem:
    """A minimum-effort reach from theta0 at rest to thetaf at rest in tf [s]."""

    case: str
    theta0: tuple[float, float, float]
    thetaf: tuple[float, float, float]
    tf: float
    elbow: tuple[float, float]  # [rad] bounds of theta2 - theta1 (anatomical range)
    wrist: tuple[float, float]  # [rad] bounds of theta3 - theta2
    omega_max: float  # [rad/s] bound on every |omega_i|


@dataclass
class OcpResult:
    """One solved (or failed) problem.

    t : (N+1,) node times [s]; x : (N+1, nx) node states (the arm's theta1..3 [rad],
    omega1..3 [rad/s] first); u : (N, nu) the piecewise-constant controls (joint torques
    [N m] or excitations [-]); T : horizon [s]; objective: the NLP objective; status: "ok"
    | "failed"; message: IPOPT's return status; iterations; wall_s [s];
    constraint_violation: IPOPT's final primal infeasibility; quantities: problem-specific
    numbers (release speed, range, ...); extra: the problem's other decision variables
    (the ball's flight time [s]); lam: the multipliers (warm start of a refined re-solve).
    """

    problem: str
    convention: str
    body: str
    mesh: Mesh
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    T: float
    objective: float
    status: str
    message: str
    iterations: int
    wall_s: float
    constraint_violation: float
    quantities: dict = field(default_factory=dict)
    lam: tuple | None = None  # (lam_x (n,), lam_g (m,)): IPOPT's multipliers, for warm starts
    extra: tuple = ()


@dataclass(frozen=True)
class Start:
    """A cold initial guess: node states x (N+1, nx), controls u (N, nu), horizon T [s],
    the problem's other decision variables ``extra``."""

    x: np.ndarray
    u: np.ndarray
    T: float
    extra: tuple = ()


def _casadi():
    import casadi

    return casadi


def _solve(nlp, x0, lbx, ubx, lbg, ubg, opts: IpoptSettings, lam=None, extra=None):
    """IPOPT on ``nlp`` from ``x0``; ``lam`` = (lam_x0, lam_g0), the multipliers of a
    previous solve of the same structure, turns on IPOPT's warm start (a refined mesh
    re-solved from the coarser optimum then needs a few iterations instead of tens);
    ``extra``: further IPOPT options (name without the ``ipopt.`` prefix -> value)."""
    ca = _casadi()
    options = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": opts.tol,
        "ipopt.max_iter": opts.max_iter,
        "ipopt.linear_solver": "mumps",
        "ipopt.mu_strategy": "adaptive",
    }
    options.update({f"ipopt.{k}": v for k, v in (extra or {}).items()})
    args = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if lam is not None:
        options.update(WARM_START)
        args.update(lam_x0=lam[0], lam_g0=lam[1])
    solver = ca.nlpsol("s", "ipopt", nlp, options)
    wall0 = time.perf_counter()
    sol = solver(**args)
    wall = time.perf_counter() - wall0
    stats = solver.stats()
    ok = bool(stats["success"])
    it = stats.get("iterations", {})
    viol = float(it["inf_pr"][-1]) if it and it.get("inf_pr") else math.nan
    return (
        np.array(sol["x"]).ravel(),
        float(sol["f"]),
        ok,
        str(stats["return_status"]),
        int(stats["iter_count"]),
        wall,
        viol,
        (np.array(sol["lam_x"]).ravel(), np.array(sol["lam_g"]).ravel()),
    )


@dataclass(frozen=True)
class Layout:
    """Index slices of the decision vector [X (N+1)*nx | U N*nu | T? | extra]."""

    N: int
    nx: int
    nu: int
    free_T: bool
    n_extra: int = 0

    @property
    def x(self) -> slice:
        return slice(0, (self.N + 1) * self.nx)

    @property
    def u(self) -> slice:
        a = (self.N + 1) * self.nx
        return slice(a, a + self.N * self.nu)

    @property
    def T(self) -> int | None:
        return self.u.stop if self.free_T else None

    @property
    def extra(self) -> slice:
        a = self.u.stop + int(self.free_T)
        return slice(a, a + self.n_extra)

    @property
    def n(self) -> int:
        return self.extra.stop


@dataclass
class Transcription:
    """The symbolic NLP pieces of one problem: decision vector ``w``, node states X (nx,
    N+1), controls U (nu, N), ``shoot(h)`` -> (X_end (nx, N), substep states (nx,
    total_substeps) in interval then substep order: each interval's states after each of
    its substeps, its end state last), and the ``layout``."""

    w: object
    X: object
    U: object
    shoot: object
    layout: Layout


def transcribe(plant: Plant, k, mesh: Mesh, *, free_T: bool, n_extra: int = 0,
               hessian: bool = True) -> Transcription:  # fmt: skip
    """Multiple shooting of ``plant`` with constants ``k`` (nk,) on ``mesh`` (see the module
    docstring); ``hessian`` False: the compiled step without second derivatives (for a
    limited-memory IPOPT)."""
    ca = _casadi()
    N, nx, nu = mesh.intervals, plant.nx, plant.nu
    lay = Layout(N, nx, nu, free_T, n_extra)
    w = ca.MX.sym("w", lay.n)
    X = ca.reshape(w[lay.x], nx, N + 1)
    U = ca.reshape(w[lay.u], nu, N)
    kd = ca.DM(np.asarray(k, dtype=float))
    # One mapped propagator per distinct substep count (intervals in first-appearance order:
    # the same graph, so the same IPOPT iterates, on every run).
    groups: dict[int, list[int]] = {}
    for j, s in enumerate(mesh.substeps):
        groups.setdefault(s, []).append(j)
    step = compiled_step(plant, mesh.scheme, hessian)
    maps = {s: _interval(step, plant, s).map(len(idx)) for s, idx in groups.items()}

    def shoot(h):
        ends: list = [None] * N
        subs: list = [None] * N
        for s, idx in groups.items():
            n = len(idx)
            out = maps[s](X[:, idx], U[:, idx], ca.repmat(h, 1, n), ca.repmat(kd, 1, n))
            for c, j in enumerate(idx):
                subs[j] = out[:, c * s : (c + 1) * s]
                ends[j] = subs[j][:, -1]
        return ca.horzcat(*ends), ca.horzcat(*subs)

    return Transcription(w, X, U, shoot, lay)


def _interval(step, plant: Plant, s: int):
    """CasADi Function ``phi(x (nx,), u (nu,), h, k (nk,)) -> (nx, s)``: the state after
    each of ``s`` steps of ``step`` over one interval h (a ``mapaccum``: one compiled step
    call per substep, the graph stays one step large)."""
    ca = _casadi()
    x = ca.MX.sym("x", plant.nx)
    u = ca.MX.sym("u", plant.nu)
    h = ca.MX.sym("h")
    k = ca.MX.sym("k", plant.nk)
    acc = step.mapaccum("acc", s)
    out = acc(x, ca.repmat(u, 1, s), ca.repmat(h / s, 1, s), ca.repmat(k, 1, s))
    return ca.Function("phi", [x, u, h, k], [out])


def path_multipliers(lam_g: np.ndarray, old: Mesh, new: Mesh, n_head: int, n_path: int):
    """IPOPT multipliers of constraints laid out as [head (n_head) | path (n_path per
    substep state, ``transcribe`` order) | tail], mapped from mesh ``old`` to ``new`` (same
    N): the head and tail are copied; a path point of ``new`` at the same time as one of
    ``old`` (substeps grow by whole factors) keeps that point's multipliers, the new points
    in between start at 0. Returns the multipliers for ``new``'s layout."""
    n_old = n_path * old.total_substeps
    head, path, tail = lam_g[:n_head], lam_g[n_head : n_head + n_old], lam_g[n_head + n_old :]
    path = path.reshape(-1, n_path)
    out, a = [], 0
    for s_old, s_new in zip(old.substeps, new.substeps):
        block = np.zeros((s_new, n_path))
        if s_new % s_old == 0:
            f = s_new // s_old
            block[f - 1 :: f] = path[a : a + s_old]
        a += s_old
        out.append(block)
    return np.concatenate([head, np.concatenate(out).ravel(), tail])


def warm_multipliers(guess, mesh: Mesh, n_head: int, n_path: int):
    """The warm-start multipliers (lam_x, lam_g) of ``guess`` (an OcpResult on the same N)
    for ``mesh``, or None."""
    if not isinstance(guess, OcpResult) or guess.lam is None:
        return None
    if guess.mesh.intervals != mesh.intervals:
        return None
    lam_x, lam_g = guess.lam
    if guess.mesh.substeps != mesh.substeps:
        lam_g = path_multipliers(lam_g, guess.mesh, mesh, n_head, n_path)
    return lam_x, lam_g


def result(sol, lay: Layout, problem, p, body, mesh, T_fixed=None) -> OcpResult:
    """An OcpResult from ``_solve``'s output ``sol`` on ``layout``; the horizon is free
    (its decision variable) unless ``T_fixed`` [s]."""
    wopt, f, ok, msg, iters, wall, viol, lam = sol
    X = wopt[lay.x].reshape(lay.N + 1, lay.nx)
    U = wopt[lay.u].reshape(lay.N, lay.nu)
    T = float(wopt[lay.T]) if lay.free_T else float(T_fixed)
    return OcpResult(
        problem=problem,
        convention=p.convention,
        body=body,
        mesh=mesh,
        t=np.linspace(0.0, T, lay.N + 1),
        x=X,
        u=U,
        T=T,
        objective=f,
        status="ok" if ok else "failed",
        message=msg,
        iterations=iters,
        wall_s=wall,
        constraint_violation=viol,
        lam=lam,
        extra=tuple(float(v) for v in wopt[lay.extra]),
    )


def relative_angles(S):
    """(theta1, theta2 - theta1, theta3 - theta2) rows of states S (>= 3 rows, any type):
    the shoulder's angle against the fixed trunk and the elbow's and wrist's joint angles."""
    return S[0, :], S[1, :] - S[0, :], S[2, :] - S[1, :]


def solve_reach(
    p: arm3.ArmParameters,
    prob: ReachProblem,
    mesh: Mesh,
    *,
    body: str = "paper",
    opts: IpoptSettings,
    guess: OcpResult | None = None,
    warm: bool = True,
) -> OcpResult:
    """Minimum-effort reach theta0 (rest) -> thetaf (rest) in tf; unbounded torques, the
    relative joint ranges and |omega_i| <= omega_max after every substep."""
    ca = _casadi()
    N = mesh.intervals
    tr = transcribe(ARM, arm_constants(p), mesh, free_T=False)
    lay = tr.layout
    h = prob.tf / N
    Xn, S = tr.shoot(ca.DM(h))
    # Without the anatomical ranges the cheapest "reach" whirls the light hand around the
    # wrist at ~50 rad/s (a passive chaotic swing): not an arm movement.
    _, elbow, wrist = relative_angles(S)
    path = ca.vertcat(elbow, wrist, S[3, :], S[4, :], S[5, :])  # (5, total substeps)
    g = ca.vertcat(ca.reshape(tr.X[:, 1:] - Xn, -1, 1), ca.reshape(path, -1, 1))
    lo = [prob.elbow[0], prob.wrist[0], -prob.omega_max, -prob.omega_max, -prob.omega_max]
    hi = [prob.elbow[1], prob.wrist[1], prob.omega_max, prob.omega_max, prob.omega_max]
    n_sub = mesh.total_substeps
    lbg = np.concatenate([np.zeros(6 * N), np.tile(lo, n_sub)])
    ubg = np.concatenate([np.zeros(6 * N), np.tile(hi, n_sub)])
    obj = h * ca.sumsqr(tr.U)
    lbx = np.full(lay.n, -np.inf)
    ubx = np.full(lay.n, np.inf)
    Xl = lbx[lay.x].reshape(N + 1, 6)
    Xu = ubx[lay.x].reshape(N + 1, 6)
    Xl[0] = Xu[0] = [*prob.theta0, 0, 0, 0]
    Xl[-1] = Xu[-1] = [*prob.thetaf, 0, 0, 0]
    lbx[lay.x], ubx[lay.x] = Xl.ravel(), Xu.ravel()
    if guess is not None and guess.mesh.intervals == N:
        w0 = np.concatenate([guess.x.ravel(), guess.u.ravel()])
    else:
        w0 = reach_guess(p, prob, N)
    lam = warm_multipliers(guess, mesh, 6 * N, 5) if warm else None
    sol = _solve({"x": tr.w, "f": obj, "g": g}, w0, lbx, ubx, lbg, ubg, opts, lam)
    res = result(sol, lay, f"reach {prob.case}", p, body, mesh, T_fixed=prob.tf)
    res.quantities = {"effort": res.objective}
    return res


def reach_guess(p: arm3.ArmParameters, prob: ReachProblem, N: int) -> np.ndarray:
    """A smooth rest-to-rest start of a reach on N intervals (the decision vector): theta
    along a cosine ramp, omega its derivative, and the torques of inverse dynamics along the
    ramp at the interval midpoints (a nearly feasible start keeps IPOPT in the gentle basin
    and cuts the iterations)."""
    s = np.linspace(0.0, 1.0, N + 1)
    ramp = 0.5 - 0.5 * np.cos(np.pi * s)
    dramp = 0.5 * np.pi * np.sin(np.pi * s) / prob.tf
    th0, thf = np.array(prob.theta0), np.array(prob.thetaf)
    Xg = np.column_stack([th0 + np.outer(ramp, thf - th0), np.outer(dramp, thf - th0)])
    sm = (np.arange(N) + 0.5) / N
    ramp_m = 0.5 - 0.5 * np.cos(np.pi * sm)
    d1 = 0.5 * np.pi * np.sin(np.pi * sm) / prob.tf
    d2 = 0.5 * np.pi**2 * np.cos(np.pi * sm) / prob.tf**2
    Ug = np.array(
        [
            arm3.inverse_dynamics(
                tuple(th0 + r * (thf - th0)), tuple(a * (thf - th0)), tuple(b * (thf - th0)), p
            )
            for r, a, b in zip(ramp_m, d1, d2)
        ]
    )
    return np.concatenate([Xg.ravel(), Ug.ravel()])


def piecewise_torque(res: OcpResult):
    """tau(t) [N m] of a torque-driven result: the interval's control, held constant
    (right-continuous; t >= T holds the last one)."""
    h = res.T / res.mesh.intervals
    N = res.mesh.intervals

    def tau(t: float):
        k = min(max(int(math.floor(t / h + 1e-9)), 0), N - 1)
        return tuple(float(v) for v in res.u[k])

    return tau


def reintegrate(res: OcpResult, p: arm3.ArmParameters, *, tol: float):
    """States at the nodes (N+1, 6) from scipy DOP853 at rtol = atol = ``tol`` over each
    control interval with the result's piecewise-constant torques: the independent check of
    the transcription (the arm's state continues across the nodes)."""
    from scipy.integrate import solve_ivp

    rhs = arm3.make_rhs(p)
    N = res.mesh.intervals
    y = np.array(res.x[0], dtype=float)
    out = [y.copy()]
    for k in range(N):
        tau = tuple(float(v) for v in res.u[k])
        sol = solve_ivp(
            lambda t, z, tau=tau: rhs(t, z, tau),  # bind this interval's tau (late binding)
            (res.t[k], res.t[k + 1]),
            y,
            method=REINTEGRATION,
            rtol=tol,
            atol=tol,
        )
        y = sol.y[:, -1]
        out.append(y.copy())
    return np.array(out)


def local_errors(res: OcpResult, p: arm3.ArmParameters, *, tol: float):
    """(N,) per-interval defect of the transcription: max over the 6 states of |x(h) -
    x_{k+1}| [rad or rad/s], x(h) integrated over interval k from the optimizer's node x_k
    under tau_k by the library's compiled per-member DOPRI5 (``arm3.integrators.members``,
    rtol = atol = ``tol``; all N intervals in one call). It is the interval's own integration
    error (continuity holds to IPOPT's tolerance): the indicator of where to refine."""
    from arm3.integrators.members import integrate
    from arm3.integrators.scalar import Tolerances

    N = res.mesh.intervals
    out = integrate(
        arm3.coefficients(p),
        np.ascontiguousarray(res.x[:-1].T, dtype=float),
        np.array([0.0, res.T / N]),  # autonomous: every interval from t = 0
        tol=Tolerances(rtol=tol, atol=tol),
        tau=np.ascontiguousarray(res.u.T, dtype=float),
    )
    return np.abs(out.y[-1] - res.x[1:].T).max(axis=0)


def refined_mesh(mesh: Mesh, local: np.ndarray, goal: float, amplification: float,
                 max_substeps: int) -> Mesh:  # fmt: skip
    """The next mesh of an error-driven refinement: every interval k whose local error
    ``local[k]`` exceeds its share of the end-state goal, tol = goal / (amplification * N)
    (``amplification`` [-]: the measured ratio of the end error to the summed local
    errors), gets its substeps multiplied by the power of two 2^j that the scheme's order
    predicts brings it below tol (local[k] / 2^(j*order) <= tol), capped at
    ``max_substeps``. Intervals already below tol keep theirs."""
    N = mesh.intervals
    tol = goal / (max(amplification, 1.0) * N)
    new = []
    for s, e in zip(mesh.substeps, local):
        if e > tol:
            j = max(1, math.ceil(math.log2(e / tol) / mesh.order - 1e-12))
            s = min(max_substeps, s * 2**j)
        new.append(s)
    return Mesh(N, tuple(new), mesh.scheme)
