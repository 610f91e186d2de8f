"""Positions, velocities, energies and power of the arm; y is up, the shoulder at the origin."""

from __future__ import annotations

from .dynamics import _cos, _sin, coefficients, damping_torques
from .parameters import ArmParameters


def joint_positions(q, p: ArmParameters):
    """Shoulder, elbow, wrist and hand positions [m], as four (x, y) pairs.

    ``q`` is (3,) absolute angles [rad]; x_i = sin(theta_i), y_i = sign cos(theta_i)
    per unit length (sign = +1 upright, -1 hanging). Works elementwise on arrays.
    """
    s = p.sign
    x, y = 0.0 * q[0], 0.0 * q[0]
    out = [(x, y)]
    for L, th in zip(p.lengths, q):
        x = x + L * _sin(th)
        y = y + s * L * _cos(th)
        out.append((x, y))
    return tuple(out)


def mass_positions(q, p: ArmParameters):
    """Positions (x, y) [m] of the three mass points (paper eqs 9-10), a 3-tuple of pairs."""
    s = p.sign
    joints = joint_positions(q, p)
    return tuple(
        (joints[i][0] + z * _sin(q[i]), joints[i][1] + s * z * _cos(q[i]))
        for i, z in enumerate(p.coms)
    )


def mass_velocities(q, u, p: ArmParameters):
    """Velocities (vx, vy) [m/s] of the three mass points (paper eqs 11-12)."""
    s = p.sign
    vx, vy = 0.0 * u[0], 0.0 * u[0]
    out = []
    for i, (L, z) in enumerate(zip(p.lengths, p.coms)):
        c, sn = _cos(q[i]), _sin(q[i])
        out.append((vx + z * c * u[i], vy - s * z * sn * u[i]))
        vx = vx + L * c * u[i]
        vy = vy - s * L * sn * u[i]
    return tuple(out)


def hand_position(q, p: ArmParameters):
    """Hand (distal end of segment 3) position (x, y) [m]."""
    return joint_positions(q, p)[3]


def hand_velocity(q, u, p: ArmParameters):
    """Hand velocity (vx, vy) [m/s] for angles q [rad] and rates u [rad/s]."""
    s = p.sign
    vx = sum(L * _cos(th) * w for L, th, w in zip(p.lengths, q, u))
    vy = -s * sum(L * _sin(th) * w for L, th, w in zip(p.lengths, q, u))
    return (vx, vy)


def kinetic_energy(q, u, p: ArmParameters):
    """Kinetic energy K [J] (paper eq 7) from the mass-point velocities plus I_i u_i^2 / 2.

    Computed from the kinematics, not from M(q), so it checks the dynamics independently.
    """
    v = mass_velocities(q, u, p)
    inertias = (p.I1, p.I2, p.I3)
    return sum(
        0.5 * m * (vx * vx + vy * vy) + 0.5 * inertia * w * w
        for m, (vx, vy), inertia, w in zip(p.masses, v, inertias, u)
    )


def potential_energy(q, p: ArmParameters):
    """Potential energy P = g sum m_i y_i [J] (paper eq 8), y from the shoulder joint."""
    return sum(p.g * m * y for m, (_, y) in zip(p.masses, mass_positions(q, p)))


def total_energy(q, u, p: ArmParameters):
    """K + P [J]."""
    return kinetic_energy(q, u, p) + potential_energy(q, p)


def power(u, tau, p: ArmParameters):
    """Power [W] delivered by joint torques tau [N m] and joint damping at rates u [rad/s].

    Equals dE/dt along solutions of the corrected model.
    """
    d = damping_torques(u, coefficients(p))
    r = (u[0], u[1] - u[0], u[2] - u[1])
    return sum((tau[i] + d[i]) * r[i] for i in range(3))
