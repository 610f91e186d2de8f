"""Vectorized integration of N trajectories at once, for perturbation grids.

States are arrays of shape (6, N): rows theta1..3 [rad], omega1..3 [rad/s]; columns are
members. Body parameters may differ per member (``Coefficients.stack``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .dynamics import Coefficients, coefficients
from .integrators import (
    A21,
    A31,
    A32,
    A41,
    A42,
    A43,
    A51,
    A52,
    A53,
    A54,
    A61,
    A62,
    A63,
    A64,
    A65,
    B1,
    B3,
    B4,
    B5,
    B6,
    C2,
    C3,
    C4,
    C5,
    E1,
    E3,
    E4,
    E5,
    E6,
    E7,
)  # fmt: skip
from .parameters import ArmParameters

TorqueFn = Callable[[float], np.ndarray]
"""tau(t) -> array broadcastable to (3, N) [N m]."""


def batch_coefficients(params: list[ArmParameters], model: str = "corrected") -> Coefficients:
    """Coefficients for N members, each field an array of shape (N,)."""
    return Coefficients.stack([coefficients(p, model) for p in params])


def batch_rhs(t: float, Y: np.ndarray, tau, k: Coefficients) -> np.ndarray:
    """dY/dt, shape (6, N), for states Y (6, N) and torques tau [N m]: a scalar, one
    (shoulder, elbow, wrist) triple of shape (3,) or (3, 1) for all members, or (3, N).

    The same algebra as ``dynamics.forces`` and ``dynamics.solve_sym3``, arranged to keep
    numpy temporaries few. Works for complex Y too (complex-step differentiation).
    """
    q1, q2, q3, u1, u2, u3 = Y
    d12 = q1 - q2
    d13 = q1 - q3
    d23 = q2 - q3
    d = k.b12 * np.cos(d12)
    e = k.b13 * np.cos(d13)
    f = k.b23 * np.cos(d23)
    s12 = k.b12 * np.sin(d12)
    s13 = k.b13 * np.sin(d13)
    s23 = k.b23 * np.sin(d23)
    w1 = u1 * u1
    w2 = u2 * u2
    w3 = u3 * u3
    tau = _joint_torques(tau)
    T1 = tau[0] - k.c1 * u1
    T2 = tau[1] - k.c2 * (u2 - u1)
    T3 = tau[2] - k.c3 * (u3 - u2)
    F1 = k.G1 * np.sin(q1) - s12 * w2 - s13 * w3 + (T1 - T2)
    F2 = k.G2 * np.sin(q2) + s12 * w1 - s23 * w3 + (T2 - T3)
    F3 = k.G3 * np.sin(q3) + s13 * w1 + s23 * w2 + T3
    J1, J2, J3 = k.J1, k.J2, k.J3
    A11 = J2 * J3 - f * f
    A12 = e * f - d * J3
    A13 = d * f - J2 * e
    A22 = J1 * J3 - e * e
    A23 = d * e - J1 * f
    A33 = J1 * J2 - d * d
    inv = 1.0 / (J1 * A11 + d * A12 + e * A13)
    out = np.empty(np.broadcast_shapes(Y.shape, (6,) + np.shape(inv)), dtype=np.result_type(Y, inv))
    out[0], out[1], out[2] = u1, u2, u3
    out[3] = (A11 * F1 + A12 * F2 + A13 * F3) * inv
    out[4] = (A12 * F1 + A22 * F2 + A23 * F3) * inv
    out[5] = (A13 * F1 + A23 * F2 + A33 * F3) * inv
    return out


@dataclass(frozen=True, slots=True)
class BatchResult:
    """Output of a batch integration.

    t : (n_out,) output times [s]; y : (n_out, 6, N) states; n_steps : int steps taken
    (common to all members); n_rejected : int.
    """

    t: np.ndarray
    y: np.ndarray
    n_steps: int
    n_rejected: int = 0


def _torque(tau, t):
    return tau(t) if callable(tau) else tau


def _joint_torques(tau):
    """Torques as three rows that broadcast against (N,) member arrays.

    A 1-D tau of length 3 means one (shoulder, elbow, wrist) triple for every member;
    plain numpy broadcasting would instead align it with the member axis.
    """
    if np.ndim(tau) == 0:
        return (tau, tau, tau)
    tau = np.asarray(tau)
    if tau.shape[0] != 3 or tau.ndim > 2:
        raise ValueError(f"tau must have shape (3,), (3, 1) or (3, N) [N m], got {tau.shape}")
    return tau[:, None] if tau.ndim == 1 else tau


def rk4(
    k: Coefficients,
    y0: np.ndarray,
    t_out: np.ndarray,
    *,
    dt: float,
    tau: TorqueFn | np.ndarray | float = 0.0,
) -> BatchResult:
    """Classic fixed-step RK4 for N members, recording the state at ``t_out``.

    Parameters
    ----------
    k : Coefficients with scalar or (N,) fields.
    y0 : (6, N) initial states [rad, rad/s] at ``t_out[0]``.
    t_out : (n_out,) increasing output times [s]; each interval is split into
        ceil(interval / dt) equal steps so that outputs fall on step boundaries.
    dt : maximum step size [s].
    tau : torques [N m], constant (broadcastable to (3, N)) or a function of t.

    Returns
    -------
    BatchResult with y of shape (n_out, 6, N).
    """
    t_out = np.asarray(t_out, dtype=float)
    if dt <= 0 or not np.isfinite(dt):
        raise ValueError(f"dt must be finite and > 0 s, got {dt!r}")
    if t_out.ndim != 1 or np.any(np.diff(t_out) <= 0):
        raise ValueError("t_out must be a strictly increasing 1-D array of times [s]")
    Y = np.array(y0, dtype=float)
    out = np.empty((len(t_out),) + Y.shape)
    out[0] = Y
    n = 0
    for i in range(1, len(t_out)):
        t0, t1 = t_out[i - 1], t_out[i]
        m = max(1, int(np.ceil((t1 - t0) / dt * (1 - 1e-12))))
        h = (t1 - t0) / m
        for j in range(m):
            t = t0 + j * h
            k1 = batch_rhs(t, Y, _torque(tau, t), k)
            k2 = batch_rhs(t + h / 2, Y + (h / 2) * k1, _torque(tau, t + h / 2), k)
            k3 = batch_rhs(t + h / 2, Y + (h / 2) * k2, _torque(tau, t + h / 2), k)
            k4 = batch_rhs(t + h, Y + h * k3, _torque(tau, t + h), k)
            k2 += k3
            k1 += k4
            k1 += 2.0 * k2
            Y += (h / 6.0) * k1
        n += m
        out[i] = Y
    return BatchResult(t_out, out, n)


def dopri5(
    k: Coefficients,
    y0: np.ndarray,
    t_out: np.ndarray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    tau: TorqueFn | np.ndarray | float = 0.0,
    h0: float = 1e-4,
    max_steps: int = 1_000_000,
) -> BatchResult:
    """Adaptive Dormand-Prince 5(4) for N members with one shared step size.

    The step is accepted when the worst member's RMS error norm is <= 1, so every member
    is integrated at least as accurately as it would be alone. Outputs are hit exactly
    by shortening the step. Shapes and units as in ``rk4``.

    Raises
    ------
    RuntimeError if the step size underflows or ``max_steps`` is exceeded.
    """
    t_out = np.asarray(t_out, dtype=float)
    Y = np.array(y0, dtype=float)
    out = np.empty((len(t_out),) + Y.shape)
    out[0] = Y
    t, h = float(t_out[0]), float(h0)
    n_acc = n_rej = 0
    for i in range(1, len(t_out)):
        t_end = float(t_out[i])
        while t < t_end:
            last = h >= (t_end - t) * (1 - 1e-12)
            s = t_end - t if last else h
            f = batch_rhs
            k1 = f(t, Y, _torque(tau, t), k)
            k2 = f(t + C2 * s, Y + s * (A21 * k1), _torque(tau, t + C2 * s), k)
            k3 = f(t + C3 * s, Y + s * (A31 * k1 + A32 * k2), _torque(tau, t + C3 * s), k)
            k4 = f(
                t + C4 * s,
                Y + s * (A41 * k1 + A42 * k2 + A43 * k3),
                _torque(tau, t + C4 * s),
                k,
            )
            k5 = f(
                t + C5 * s,
                Y + s * (A51 * k1 + A52 * k2 + A53 * k3 + A54 * k4),
                _torque(tau, t + C5 * s),
                k,
            )
            k6 = f(
                t + s,
                Y + s * (A61 * k1 + A62 * k2 + A63 * k3 + A64 * k4 + A65 * k5),
                _torque(tau, t + s),
                k,
            )
            Y1 = Y + s * (B1 * k1 + B3 * k3 + B4 * k4 + B5 * k5 + B6 * k6)
            k7 = f(t + s, Y1, _torque(tau, t + s), k)
            err = s * (E1 * k1 + E3 * k3 + E4 * k4 + E5 * k5 + E6 * k6 + E7 * k7)
            sc = atol + rtol * np.maximum(np.abs(Y), np.abs(Y1))
            en = float(np.max(np.sqrt(np.mean((err / sc) ** 2, axis=0))))
            if not np.isfinite(en):
                en = 1e10
            if en <= 1.0:
                t = t_end if last else t + s
                Y = Y1
                n_acc += 1
                fac = 5.0 if en == 0 else min(5.0, max(0.2, 0.9 * en**-0.2))
                h = max(h, s * fac) if last else s * fac
            else:
                n_rej += 1
                h = s * max(0.2, 0.9 * en**-0.2)
            if h < 1e-14 * max(1.0, abs(t)) or n_acc + n_rej > max_steps:
                raise RuntimeError(f"batch dopri5 failed at t={t!r} s (h={h!r} s)")
        out[i] = Y
    return BatchResult(t_out, out, n_acc, n_rej)
