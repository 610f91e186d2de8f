"""One-trajectory simulation on an output grid with the plain-float integrator."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .dynamics import make_rhs
from .integrators import IntegrationError, IntegratorState, Tolerances, advance
from .parameters import ArmParameters


@dataclass(frozen=True, slots=True)
class Trajectory:
    """A simulated trajectory.

    t : list of n output times [s]; y : list of n states (theta1..3 [rad], omega1..3
    [rad/s]); work : list of n work values [J] done by torques and damping since t[0];
    status : "ok" or "failed"; message : "" or why it failed (then t, y stop at the last
    output reached); n_steps, n_rejected, n_rhs : integrator counters.
    """

    t: list
    y: list
    work: list
    status: str
    message: str
    n_steps: int
    n_rejected: int
    n_rhs: int


def simulate(
    p: ArmParameters,
    y0: Sequence[float],
    t_out: Sequence[float],
    *,
    model: str = "corrected",
    tol: Tolerances | None = None,
    tau: Callable[[float], Sequence[float]] | Sequence[float] = (0.0, 0.0, 0.0),
) -> Trajectory:
    """Integrate from ``y0`` (6,) at ``t_out[0]`` and record the state at every ``t_out``.

    ``tau`` is a constant (3,) torque [N m] or a function of t [s] returning one; it is
    sampled at the start of each output interval and held over it (as an FMU input is).
    A failure does not raise: it returns the part reached with ``status="failed"``.
    """
    if len(y0) != 6:
        raise ValueError(f"y0 must have 6 entries (theta1..3, omega1..3), got {len(y0)}")
    if len(t_out) < 1:
        raise ValueError("t_out must hold at least one time")
    tol = tol or Tolerances()
    rhs = make_rhs(p, model, with_work=True)
    state = IntegratorState(float(t_out[0]), tuple(float(v) for v in y0) + (0.0,))
    ts, ys, ws = [state.t], [state.y[:6]], [0.0]
    status, message = "ok", ""
    for t_next in t_out[1:]:
        u = tuple(tau(state.t)) if callable(tau) else tuple(tau)
        try:
            state = advance(rhs, state, float(t_next), u, tol)
        except IntegrationError as exc:
            status, message, state = "failed", str(exc), exc.state
            break
        ts.append(state.t)
        ys.append(state.y[:6])
        ws.append(state.y[6])
    return Trajectory(ts, ys, ws, status, message, state.n_steps, state.n_rejected, state.n_rhs)
