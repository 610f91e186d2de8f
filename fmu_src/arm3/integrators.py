"""Adaptive Dormand-Prince 5(4) for one trajectory, in plain Python floats.

The step is a pure function of its inputs, and ``advance`` returns a new immutable
``IntegratorState`` instead of mutating one, so a caller (the FMU) can snapshot and
restore the integrator exactly by keeping the state object.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

Rhs = Callable[[float, tuple, tuple], tuple]

# Dormand & Prince (1980) RK5(4)7M tableau, FSAL.
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# Error weights: 5th-order minus embedded 4th-order solution.
E1, E3, E4, E5, E6, E7 = (
    71 / 57600,
    -71 / 16695,
    71 / 1920,
    -17253 / 339200,
    22 / 525,
    -1 / 40,
)
ORDER = 5  # of the propagated solution; the error estimate is O(h^5)


class IntegrationError(RuntimeError):
    """The integrator could not reach the requested time (step too small, too many steps,
    or a non-finite state). ``state`` is the last accepted state."""

    def __init__(self, message: str, state: IntegratorState):
        super().__init__(message)
        self.state = state


class IntegratorState(NamedTuple):
    """Immutable integrator state.

    t : float, time [s]; y : tuple of floats, the state; f : tuple, dy/dt at (t, y) for
    the current input (None until first needed); h : float, the step size [s] to try
    next (0 picks one automatically); n_steps, n_rejected, n_rhs : ints, counters.
    """

    t: float
    y: tuple
    f: tuple | None = None
    h: float = 0.0
    n_steps: int = 0
    n_rejected: int = 0
    n_rhs: int = 0


@dataclass(frozen=True, slots=True)
class Tolerances:
    """Step-size control settings.

    rtol, atol : relative [-] and absolute (state units) tolerances of the RMS error norm.
    h_min : smallest step [s] allowed before failing (MATLAB's ode45 uses 16 eps |t|;
    ``h_min_rel`` reproduces that). max_steps : accepted plus rejected steps per call.
    """

    rtol: float = 1e-12
    atol: float = 1e-12
    h_min: float = 0.0
    h_min_rel: float = 16 * 2.220446049250313e-16
    max_steps: int = 1_000_000

    def __post_init__(self) -> None:
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.h_min) and self.h_min >= 0.0):
            raise ValueError(f"h_min must be finite and >= 0 s, got {self.h_min!r}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {self.max_steps!r}")


def dopri5_step(rhs: Rhs, t: float, y: tuple, f0: tuple, h: float, u: tuple):
    """One Dormand-Prince 5(4) step of size h [s] from (t, y) with dy/dt(t, y) = f0.

    ``u`` is the input held constant over the step (joint torques [N m]).
    Returns ``(y1, f1, err)``: the 5th-order solution (a tuple), dy/dt at (t + h, y1) (FSAL,
    as ``rhs`` returns it) and the local error estimate (a list), each of len(y). Pure:
    nothing is mutated. Stages are list comprehensions because ``tuple(generator)`` costs
    about twice as much in CPython and this is the FMU's inner loop.
    """
    k1 = f0
    k2 = rhs(t + C2 * h, [a + h * A21 * b for a, b in zip(y, k1)], u)
    k3 = rhs(t + C3 * h, [a + h * (A31 * b + A32 * c) for a, b, c in zip(y, k1, k2)], u)
    k4 = rhs(
        t + C4 * h,
        [a + h * (A41 * b + A42 * c + A43 * d) for a, b, c, d in zip(y, k1, k2, k3)],
        u,
    )
    k5 = rhs(
        t + C5 * h,
        [
            a + h * (A51 * b + A52 * c + A53 * d + A54 * e)
            for a, b, c, d, e in zip(y, k1, k2, k3, k4)
        ],
        u,
    )
    k6 = rhs(
        t + h,
        [
            a + h * (A61 * b + A62 * c + A63 * d + A64 * e + A65 * f)
            for a, b, c, d, e, f in zip(y, k1, k2, k3, k4, k5)
        ],
        u,
    )
    y1 = [
        a + h * (B1 * b + B3 * d + B4 * e + B5 * f + B6 * g)
        for a, b, d, e, f, g in zip(y, k1, k3, k4, k5, k6)
    ]
    k7 = rhs(t + h, y1, u)
    err = [
        h * (E1 * b + E3 * d + E4 * e + E5 * f + E6 * g + E7 * k)
        for b, d, e, f, g, k in zip(k1, k3, k4, k5, k6, k7)
    ]
    return tuple(y1), k7, err


def error_norm(err: tuple, y0: tuple, y1: tuple, rtol: float, atol: float) -> float:
    """RMS norm of ``err`` scaled by atol + rtol max(|y0|, |y1|) (Hairer's norm)."""
    acc = 0.0
    try:
        for e, a, b in zip(err, y0, y1):
            r = e / (atol + rtol * max(abs(a), abs(b)))
            acc += r * r
    except (OverflowError, ZeroDivisionError):
        # Extreme tolerances (e.g. 1e-300) overflow the ratio: report an infinite error so
        # the caller rejects the step instead of crashing.
        return math.inf
    return math.sqrt(acc / len(err))


def initial_step(rhs: Rhs, t: float, y: tuple, f0: tuple, u: tuple, tol: Tolerances) -> float:
    """Hairer's starting step size [s] (Solving ODEs I, II.4)."""
    sc = [tol.atol + tol.rtol * abs(a) for a in y]
    d0 = math.sqrt(sum((a / s) ** 2 for a, s in zip(y, sc)) / len(y))
    d1 = math.sqrt(sum((a / s) ** 2 for a, s in zip(f0, sc)) / len(y))
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    y1 = tuple(a + h0 * b for a, b in zip(y, f0))
    f1 = rhs(t + h0, y1, u)
    d2 = math.sqrt(sum(((a - b) / s) ** 2 for a, b, s in zip(f1, f0, sc)) / len(y)) / h0
    if max(d1, d2) <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / ORDER)
    return min(100 * h0, h1)


def advance(
    rhs: Rhs, state: IntegratorState, t_end: float, u: tuple, tol: Tolerances
) -> IntegratorState:
    """Integrate from ``state.t`` to exactly ``t_end`` [s] with the input ``u`` held constant.

    The last step is shortened to land on ``t_end``, but the step size carried in the
    returned state is the controller's proposal, so short communication steps do not
    throttle later ones. Raises ``IntegrationError`` (carrying the last good state) if
    ``t_end`` is non-finite or before ``state.t``, a step falls below the minimum step
    size, ``max_steps`` is exceeded, or the derivative (e.g. from a NaN input) is non-finite.
    """
    if not (math.isfinite(t_end) and t_end >= state.t):
        # A NaN t_end would otherwise never be reached and spin until max_steps.
        raise IntegrationError(
            f"t_end must be finite and >= the state's t={state.t!r} s, got {t_end!r}", state
        )
    t, y, h = state.t, state.y, state.h
    n_steps, n_rej, n_rhs = state.n_steps, state.n_rejected, state.n_rhs
    rtol, atol = tol.rtol, tol.atol
    # The input may change between calls, so the FSAL derivative is recomputed once.
    f = rhs(t, y, u)
    n_rhs += 1
    if not all(math.isfinite(v) for v in f):
        raise IntegrationError(
            f"non-finite derivative at t={t!r} s for the input u={u!r} "
            "(a NaN or infinite torque or state)",
            state,
        )
    if t_end == t:
        return IntegratorState(t, y, f, h, n_steps, n_rej, n_rhs)
    if h <= 0.0:
        h = initial_step(rhs, t, y, f, u, tol)
        n_rhs += 1
    span = t_end - t
    attempts = 0
    while True:
        remaining = t_end - t
        last = h >= remaining * (1.0 - 1e-12)
        step = remaining if last else h
        # MATLAB's 16 eps |t| floor is 0 at t = 0; using the end time too keeps a hopeless
        # step from shrinking towards 0 for max_steps iterations.
        h_floor = max(tol.h_min, tol.h_min_rel * max(abs(t), abs(t_end)))
        if step < h_floor and not last:
            raise IntegrationError(
                f"step size {step:.3g} s fell below the minimum {h_floor:.3g} s at t={t!r} s "
                "(unable to meet integration tolerances)",
                IntegratorState(t, y, f, h, n_steps, n_rej, n_rhs),
            )
        attempts += 1
        if attempts > tol.max_steps:
            raise IntegrationError(
                f"more than max_steps={tol.max_steps} steps needed for {span!r} s",
                IntegratorState(t, y, f, h, n_steps, n_rej, n_rhs),
            )
        y1, f1, err = dopri5_step(rhs, t, y, f, step, u)
        n_rhs += 6
        en = error_norm(err, y, y1, rtol, atol)
        if not math.isfinite(en):
            en = 1e10  # treat overflow as a rejected step and shrink h
        if en <= 1.0:
            factor = 5.0 if en == 0.0 else min(5.0, max(0.2, 0.9 * en ** (-1.0 / ORDER)))
            t = t_end if last else t + step
            y, f = y1, f1
            n_steps += 1
            proposal = step * factor
            # Keep the uncut proposal after a shortened final step.
            h = max(proposal, h) if last and step < h else proposal
            if last:
                return IntegratorState(t, y, f, h, n_steps, n_rej, n_rhs)
        else:
            n_rej += 1
            h = step * max(0.2, 0.9 * en ** (-1.0 / ORDER))
