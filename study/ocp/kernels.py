"""Compiled CasADi kernels of the transcription: one explicit Runge-Kutta step of a plant.

Why compiled: IPOPT's exact Hessian of the throw spends ~80 ms per iteration in CasADi's
SX virtual machine (the Hessian of one RK4 step of the arm is ~14,000 instructions, 320
steps per evaluation); the same step and derivatives compiled to C take ~9 ms. A step
is generated once per (plant, scheme) with the plant's constants as an *input* ``k``, so
one library serves every body; it is written as C by CasADi's code generator, compiled
with the system C compiler (``$CC`` or ``cc``, as ``arm3.integrators.members``) into
``$ARM3_CACHE/ocp`` (default ``~/.cache/arm3/ocp``), keyed by the hash of the C text and
the flags, and loaded with ``casadi.external``.

The library holds the step and the derivative functions IPOPT's exact Hessian asks for
(CasADi looks them up by name: ``jac_step``, ``fwd1_step``, ``adj1_step`` and their
Jacobians). ``-O0``: compiling takes seconds instead of ~15 s at ``-O1`` for ~10 % slower
evaluation (measured here on the throw: 2.4 against 2.1 s).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from study.params.ocp import SCHEMES

ORDER = {"rk4": 4, "rk8": 8}  # the order of accuracy of each scheme of ``SCHEMES``
SCHEME_NAMES = {"rk4": "classical RK4", "rk8": "DOP853's order-8 Runge-Kutta"}  # see tableau
assert set(ORDER) == set(SCHEME_NAMES) == set(SCHEMES)
CFLAGS = ("-O0", "-fPIC", "-shared", "-ffp-contract=off")


class CompilerError(RuntimeError):
    """No C compiler, or compiling a kernel failed (the message holds its output)."""


@dataclass(frozen=True)
class Plant:
    """A controlled ODE x' = f(x, u; k) for the transcription.

    name: cache key part (with ``version``, it must change whenever ``rhs`` does);
    nx, nu, nk: sizes of the state, control and constant vectors; rhs(x, u, k, ca) -> list
    of nx CasADi SX expressions (x, u, k: SX column vectors; ``ca`` the casadi module).
    """

    name: str
    nx: int
    nu: int
    nk: int
    rhs: Callable
    version: str = "1"


def tableau(scheme: str):
    """Butcher tableau (A (s, s), b (s,), c (s,)) of an explicit scheme of ``SCHEMES``:
    "rk4" (classical, order 4) or "rk8" (the 12-stage order-8 propagator of Dormand and
    Prince's DOP853; Hairer, Norsett & Wanner, Solving ODEs I, 2nd ed., 1993, Sec. II.10)."""
    if scheme == "rk4":
        A = np.zeros((4, 4))
        A[1, 0], A[2, 1], A[3, 2] = 0.5, 0.5, 1.0
        return A, np.array([1.0, 2.0, 2.0, 1.0]) / 6.0, np.array([0.0, 0.5, 0.5, 1.0])
    if scheme == "rk8":
        # The same coefficients scipy's DOP853 steps with (its 8th-order solution b; the
        # embedded error estimators and the dense-output stages 13..16 are not used).
        from scipy.integrate._ivp import dop853_coefficients as d

        s = d.N_STAGES
        return np.array(d.A[:s, :s]), np.array(d.B), np.array(d.C[:s])
    raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")


def cache_dir() -> Path:
    """``$ARM3_CACHE/ocp`` (default ``~/.cache/arm3/ocp``)."""
    return Path(os.environ.get("ARM3_CACHE", Path.home() / ".cache" / "arm3")) / "ocp"


def step_expression(plant: Plant, tableau):
    """CasADi SX Function ``step(x (nx,), u (nu,), dt, k (nk,)) -> x(dt)``: one step of the
    explicit Runge-Kutta ``tableau`` = (A (s, s), b (s,), c (s,)) of ``plant``."""
    import casadi as ca

    A, b, _ = tableau
    x = ca.SX.sym("x", plant.nx)
    u = ca.SX.sym("u", plant.nu)
    dt = ca.SX.sym("dt")
    k = ca.SX.sym("k", plant.nk)

    def f(y):
        return ca.vertcat(*plant.rhs(y, u, k, ca))

    stages = []
    for i in range(len(b)):
        yi = x
        for j in range(i):
            if A[i, j] != 0.0:
                yi = yi + (dt * float(A[i, j])) * stages[j]
        stages.append(f(yi))
    y = x + dt * sum(float(bi) * ki for bi, ki in zip(b, stages) if bi != 0.0)
    return ca.Function("step", [x, u, dt, k], [y])


def _library_source(step, hessian: bool = True) -> str:
    import casadi as ca

    fwd, adj = step.forward(1), step.reverse(1)
    funcs = [step, step.jacobian(), fwd, adj, fwd.jacobian(), adj.jacobian()]
    if not hessian:  # a quasi-Newton (limited-memory) IPOPT asks for first derivatives only
        funcs = [step, step.jacobian(), fwd, adj]
    with tempfile.TemporaryDirectory(prefix="arm3_ocp_cg_") as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)  # CasADi's code generator writes into the working directory
        try:
            cg = ca.CodeGenerator("kernel.c", {"with_header": False})
            for fn in funcs:
                cg.add(fn)
            cg.generate()
            return Path(tmp, "kernel.c").read_text()
        finally:
            os.chdir(cwd)


def _compile(source: str, path: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc")
    if not cc:
        raise CompilerError("no C compiler: install one (cc) or set CC")
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        src, out = Path(tmp) / "kernel.c", Path(tmp) / path.name
        src.write_text(source)
        cmd = [cc, *CFLAGS, "-o", str(out), str(src), "-lm"]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            raise CompilerError(f"{' '.join(cmd)} failed:\n{run.stderr[-4000:]}")
        os.replace(out, path)  # atomic: concurrent workers may race to build the same file


@cache
def compiled_step(plant: Plant, scheme: str, hessian: bool = True):
    """The compiled ``step(x, u, dt, k)`` of ``plant`` with ``scheme`` (see the module
    docstring): a CasADi external Function, built on first use and cached on disk (and
    per process). ``hessian`` False leaves out the second-derivative functions (for
    IPOPT's limited-memory Hessian: a smaller library that compiles much faster)."""
    import casadi as ca

    expr = step_expression(plant, tableau(scheme))
    source = _library_source(expr, hessian)
    digest = hashlib.sha256((source + " ".join(CFLAGS)).encode()).hexdigest()[:16]
    path = cache_dir() / f"{plant.name}-{scheme}-{digest}.so"
    if not path.exists():
        _compile(source, path)
    return ca.external("step", str(path))
