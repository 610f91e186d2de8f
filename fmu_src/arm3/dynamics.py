r"""Equations of motion M(q) q'' = F(q, q', tau) of the three-segment arm.

Angles are absolute: theta_i is segment i's angle from the vertical axis, positive
towards +x. The joint torques tau = (shoulder, elbow, wrist) act between bodies::

            hand o                  tau_i acts on segment i from segment i-1
                  \  segment 3      (the fixed trunk for i = 1); -tau_i acts
         wrist (3) o                back on segment i-1. Hence the generalized
                  /  segment 2      forces on the absolute angles are
         elbow (2) o                    Q = (T1 - T2, T2 - T3, T3),
                   |  segment 1     with T_i = tau_i - c_i r_i the net joint
      shoulder (1) o  fixed at A    torque and r = (u1, u2 - u1, u3 - u2) the
        =========                   relative joint rates [rad/s].

With the constants (``sign`` = +1 upright, -1 hanging)

    J1 = I1 + m1 z1^2 + (m2 + m3) L1^2     b12 = L1 (m2 z2 + m3 L2)
    J2 = I2 + m2 z2^2 + m3 L2^2            b13 = L1 m3 z3
    J3 = I3 + m3 z3^2                      b23 = L2 m3 z3
    G1 = sign g (m1 z1 + (m2 + m3) L1)     G2 = sign g (m2 z2 + m3 L2)     G3 = sign g m3 z3

the corrected equations are, with d_ij = theta_i - theta_j and M symmetric,

    M = [[J1, b12 cos d12, b13 cos d13], [., J2, b23 cos d23], [., ., J3]]
    F1 = G1 sin th1 - b12 sin d12 u2^2 - b13 sin d13 u3^2 + Q1
    F2 = G2 sin th2 + b12 sin d12 u1^2 - b23 sin d23 u3^2 + Q2
    F3 = G3 sin th3 + b13 sin d13 u1^2 + b23 sin d23 u2^2 + Q3

The paper's printed eq 17 has J2 = m2 L1^2 in place of m2 z2^2 + m3 L2^2; every other
printed coefficient agrees with the derivation (``tests/test_derivation.py``).
``model="printed"`` reproduces that misprint (keeping I2, so it reduces to the printed
text at I = 0); it is never the default.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import cos, sin
from typing import Any

from .parameters import ArmParameters, check_model


@dataclass(frozen=True, slots=True)
class Coefficients:
    """Constant coefficients of the equations of motion (see the module docstring).

    Fields are floats, or numpy arrays of shape (N,) for a batch (``stack``).
    Units: J [kg m^2], b [kg m^2], G [N m], c [N m s/rad].
    """

    J1: Any
    J2: Any
    J3: Any
    b12: Any
    b13: Any
    b23: Any
    G1: Any
    G2: Any
    G3: Any
    c1: Any
    c2: Any
    c3: Any

    @staticmethod
    def stack(items: list[Coefficients]) -> Coefficients:
        """Coefficients of N members as numpy arrays of shape (N,)."""
        import numpy as np

        names = Coefficients.__slots__
        return Coefficients(
            **{n: np.array([getattr(c, n) for c in items], dtype=float) for n in names}
        )


def coefficients(p: ArmParameters, model: str = "corrected") -> Coefficients:
    """Coefficients of ``M q'' = F`` for parameters ``p`` and ``model`` (corrected|printed)."""
    check_model(model)
    s = p.sign
    m23 = p.m2 + p.m3
    if model == "corrected":
        J2 = p.I2 + p.m2 * p.z2**2 + p.m3 * p.L2**2
    else:
        J2 = p.I2 + p.m2 * p.L1**2  # eq 17 as printed
    return Coefficients(
        J1=p.I1 + p.m1 * p.z1**2 + m23 * p.L1**2,
        J2=J2,
        J3=p.I3 + p.m3 * p.z3**2,
        b12=p.L1 * (p.m2 * p.z2 + p.m3 * p.L2),
        b13=p.L1 * p.m3 * p.z3,
        b23=p.L2 * p.m3 * p.z3,
        G1=s * p.g * (p.m1 * p.z1 + m23 * p.L1),
        G2=s * p.g * (p.m2 * p.z2 + p.m3 * p.L2),
        G3=s * p.g * p.m3 * p.z3,
        c1=p.c1,
        c2=p.c2,
        c3=p.c3,
    )


def mass_matrix(q, k: Coefficients):
    """Mass matrix M(q) [kg m^2] as a nested 3x3 tuple, for angles q (3,) [rad].

    Works elementwise for float or array-valued q and ``k``.
    """
    q1, q2, q3 = q
    m12 = k.b12 * _cos(q1 - q2)
    m13 = k.b13 * _cos(q1 - q3)
    m23 = k.b23 * _cos(q2 - q3)
    return ((k.J1, m12, m13), (m12, k.J2, m23), (m13, m23, k.J3))


def joint_torques_to_generalized(T):
    """Generalized forces Q = (T1 - T2, T2 - T3, T3) [N m] from net joint torques T (3,)."""
    T1, T2, T3 = T
    return (T1 - T2, T2 - T3, T3)


def damping_torques(u, k: Coefficients):
    """Damping joint torques -c_i r_i [N m] for absolute rates u (3,) [rad/s]."""
    u1, u2, u3 = u
    return (-k.c1 * u1, -k.c2 * (u2 - u1), -k.c3 * (u3 - u2))


def free_forces(q, u, k: Coefficients):
    """Gravity plus velocity-product terms of F [N m], without joint torques or damping."""
    q1, q2, q3 = q
    u1, u2, u3 = u
    s12 = k.b12 * _sin(q1 - q2)
    s13 = k.b13 * _sin(q1 - q3)
    s23 = k.b23 * _sin(q2 - q3)
    w1, w2, w3 = u1 * u1, u2 * u2, u3 * u3
    return (
        k.G1 * _sin(q1) - s12 * w2 - s13 * w3,
        k.G2 * _sin(q2) + s12 * w1 - s23 * w3,
        k.G3 * _sin(q3) + s13 * w1 + s23 * w2,
    )


def forces(q, u, tau, k: Coefficients):
    """Right-hand side F(q, u, tau) [N m] of M q'' = F, damping included."""
    d = damping_torques(u, k)
    Q = joint_torques_to_generalized((tau[0] + d[0], tau[1] + d[1], tau[2] + d[2]))
    f = free_forces(q, u, k)
    return (f[0] + Q[0], f[1] + Q[1], f[2] + Q[2])


def solve_sym3(M, F):
    """Solve M x = F for a symmetric 3x3 M by cofactors; elementwise over arrays."""
    (a, d, e), (_, b, f), (_, _, c) = M
    A11 = b * c - f * f
    A12 = e * f - d * c
    A13 = d * f - b * e
    A22 = a * c - e * e
    A23 = d * e - a * f
    A33 = a * b - d * d
    F1, F2, F3 = F
    inv_det = 1.0 / (a * A11 + d * A12 + e * A13)
    return (
        (A11 * F1 + A12 * F2 + A13 * F3) * inv_det,
        (A12 * F1 + A22 * F2 + A23 * F3) * inv_det,
        (A13 * F1 + A23 * F2 + A33 * F3) * inv_det,
    )


def accelerations(q, u, tau, p: ArmParameters, model: str = "corrected"):
    """Angular accelerations q'' [rad/s^2] (3-tuple) for angles q [rad], rates u [rad/s]
    and joint torques tau [N m] (shoulder, elbow, wrist), each of length 3."""
    k = coefficients(p, model)
    return solve_sym3(mass_matrix(q, k), forces(q, u, tau, k))


def inverse_dynamics(q, u, qdd, p: ArmParameters, model: str = "corrected"):
    """Joint torques tau [N m] (3-tuple) that produce accelerations qdd [rad/s^2] at
    angles q [rad] and rates u [rad/s]; the exact inverse of ``accelerations``."""
    k = coefficients(p, model)
    M = mass_matrix(q, k)
    f = free_forces(q, u, k)
    Q = tuple(sum(M[i][j] * qdd[j] for j in range(3)) - f[i] for i in range(3))
    # Invert Q = (T1 - T2, T2 - T3, T3) from the wrist inwards.
    T3 = Q[2]
    T2 = Q[1] + T3
    T1 = Q[0] + T2
    d = damping_torques(u, k)
    return (T1 - d[0], T2 - d[1], T3 - d[2])


def make_rhs(
    p: ArmParameters, model: str = "corrected", *, with_work: bool = False
) -> Callable[[float, tuple, tuple], tuple]:
    """Fast plain-float right-hand side ``rhs(t, y, tau) -> dy/dt``.

    ``y = (theta1, theta2, theta3, omega1, omega2, omega3)`` [rad, rad/s]; with
    ``with_work`` a 7th entry holds the work W [J] done by the joint torques and damping,
    whose rate is their power. ``tau`` is (3,) [N m]. Returns a tuple of len(y) floats.

    This is the same algebra as ``forces`` and ``solve_sym3``, inlined with the
    constants bound as locals because the FMU calls it ~10^4 times per simulated second.
    """
    k = coefficients(p, model)
    J1, J2, J3 = k.J1, k.J2, k.J3
    b12, b13, b23 = k.b12, k.b13, k.b23
    G1, G2, G3 = k.G1, k.G2, k.G3
    c1, c2, c3 = k.c1, k.c2, k.c3

    def rhs(t, y, tau):
        q1, q2, q3, u1, u2, u3 = y[0], y[1], y[2], y[3], y[4], y[5]
        d12 = q1 - q2
        d13 = q1 - q3
        d23 = q2 - q3
        d = b12 * cos(d12)
        e = b13 * cos(d13)
        f = b23 * cos(d23)
        s12 = b12 * sin(d12)
        s13 = b13 * sin(d13)
        s23 = b23 * sin(d23)
        w1 = u1 * u1
        w2 = u2 * u2
        w3 = u3 * u3
        r2 = u2 - u1
        r3 = u3 - u2
        T1 = tau[0] - c1 * u1
        T2 = tau[1] - c2 * r2
        T3 = tau[2] - c3 * r3
        F1 = G1 * sin(q1) - s12 * w2 - s13 * w3 + T1 - T2
        F2 = G2 * sin(q2) + s12 * w1 - s23 * w3 + T2 - T3
        F3 = G3 * sin(q3) + s13 * w1 + s23 * w2 + T3
        A11 = J2 * J3 - f * f
        A12 = e * f - d * J3
        A13 = d * f - J2 * e
        A22 = J1 * J3 - e * e
        A23 = d * e - J1 * f
        A33 = J1 * J2 - d * d
        inv = 1.0 / (J1 * A11 + d * A12 + e * A13)
        a1 = (A11 * F1 + A12 * F2 + A13 * F3) * inv
        a2 = (A12 * F1 + A22 * F2 + A23 * F3) * inv
        a3 = (A13 * F1 + A23 * F2 + A33 * F3) * inv
        if with_work:
            return (u1, u2, u3, a1, a2, a3, T1 * u1 + T2 * r2 + T3 * r3)
        return (u1, u2, u3, a1, a2, a3)

    return rhs


def _sin(x):
    # math.sin for floats (fast path), numpy for arrays, so one formula serves both.
    return sin(x) if isinstance(x, float) else _np().sin(x)


def _cos(x):
    return cos(x) if isinstance(x, float) else _np().cos(x)


def _np():
    import numpy as np

    return np
