"""The ``grids`` section: the perturbation grids, FTLE and the FMU sample (``study.grids``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import arm3
from arm3.names import CONVENTIONS, PARAMETER_UNITS

from study.params.ivp import Vec3
from study.params.readers import BVP_ID, IVP_ID, ParamsError
from study.params.schema import param

EXECUTORS = ("local", "dask")
INTEGRATORS = ("dopri5", "rk4")
T_PRED_INTEGRATORS = ("dopri5", "dop853")  # study.grids.t_pred
# Error-controlled members must be at least this tight (rtol = atol <= 1e-10): looser ones
# let the integration error, not the arm, decide the statistics past ~1 s.
MAX_GRID_TOL = 1e-10
TORQUE_KINDS = ("constant", "pulse")
# The body grid may scale the geometry and the masses (not g, inertias or damping).
BODY_FIELDS = tuple(n for n, unit in PARAMETER_UNITS.items() if unit in ("m", "kg"))


@dataclass(frozen=True, kw_only=True)
class LogRange:
    """``count`` values log-spaced from ``min`` to ``max`` (both > 0, inclusive)."""

    min: float = param(doc="smallest value", gt=0)
    max: float = param(doc="largest value", gt=0)
    count: int = param("-", "number of values", ge=1)

    def check(self, path: str) -> None:
        if self.max < self.min:
            raise ParamsError(f"{path}.max", f"must be >= min = {self.min!r}, got {self.max!r}")

    def values(self) -> tuple[float, ...]:
        """The values, ascending; one value ``min`` when count == 1."""
        if self.count == 1:
            return (self.min,)
        a, b = math.log10(self.min), math.log10(self.max)
        return tuple(10 ** (a + (b - a) * i / (self.count - 1)) for i in range(self.count))


@dataclass(frozen=True, kw_only=True)
class InitialGrid:
    """Grid 1: y0 + delta * d for ``directions`` seeded random unit vectors d in R^6."""

    horizon: float = param("s", "integration horizon", gt=0)
    deltas: LogRange = param("rad, rad/s", "perturbation sizes (Euclidean in R^6)")
    directions: int = param("-", "random unit directions per delta", ge=1)


@dataclass(frozen=True, kw_only=True)
class TorqueGrid:
    """Grid 2: one joint at a time, constant or pulse torque of +-amplitude [N m]."""

    horizon: float = param("s", "integration horizon", gt=0)
    amplitudes: LogRange = param("N m", "torque amplitudes")
    joints: tuple[int, ...] = param("-", "joints (1 shoulder, 2 elbow, 3 wrist)", choices=(1, 2, 3))
    kinds: tuple[str, ...] = param(doc="torque kinds", choices=TORQUE_KINDS, distinct=True)
    signs: tuple[float, ...] = param("-", "signs of the torque", choices=(1.0, -1.0))
    pulse_start: float = param("s", "start of the pulse", ge=0)
    pulse_width: float = param("s", "width of the pulse", gt=0)


@dataclass(frozen=True, kw_only=True)
class BodyGrid:
    """Grid 3: each field of ``fields`` scaled by (1 + rel * u), u uniform in [-1, 1]."""

    horizon: float = param("s", "integration horizon", gt=0)
    fields: tuple[str, ...] = param(doc="scaled fields", choices=BODY_FIELDS, distinct=True)
    rel: tuple[float, ...] = param("-", "relative spreads", gt=0, lt=0.5, why="a few percent")
    samples: int = param("-", "draws per rel", ge=1)


@dataclass(frozen=True, kw_only=True)
class BvpGrid:
    """Grid 4: Table II cases with Tf and thetaf perturbed, several methods and guesses."""

    cases: tuple[str, ...] = param(
        doc="Table II rows",
        pattern=BVP_ID,
        pattern_message="unknown Table II case id {raw!r}",
        refs="bvp.cases",
    )
    tf: tuple[float, ...] = param("s", "horizons", gt=0)
    thetaf_deltas: tuple[float, ...] = param("rad", "perturbations of thetaf", ge=0)
    phases: tuple[int, ...] = param("-", "shooting phases (1 = single shooting)", ge=1)
    shooting_tf: tuple[float, ...] = param("s", "horizons that also get shooting", gt=0)
    collocation_guesses: tuple[Vec3, ...] = param("rad/s", "constant omega guesses")
    shooting_guess_omega: Vec3 = param("rad/s", "constant omega guess of shooting")
    branch_tol: float = param("rad/s", "omega(0) clustering radius", gt=0)
    n: int = param("-", "mesh points of each problem", ge=2)


GRID_TOL = {"gt": 0, "le": MAX_GRID_TOL, "why": "accurate grids"}


@dataclass(frozen=True, kw_only=True)
class GridsSettings:
    """``grids``: the shared engine settings and the four grids."""

    seed: int = param("-", "numpy Generator seed", ge=0)
    executor: str = param(doc="local (spawned processes) or dask", choices=EXECUTORS)
    workers: int = param("-", "processes", ge=1)
    dask_address: str | None = param(doc="Dask scheduler address; null: a LocalCluster")
    chunk: int = param("-", "members per task", ge=1)
    integrator: str = param(doc="dopri5 (error control) or rk4 (opt-in)", choices=INTEGRATORS)
    rtol: float = param("-", "member DOPRI5 relative tolerance", **GRID_TOL)
    atol: float = param("rad, rad/s", "member DOPRI5 absolute tolerance", **GRID_TOL)
    max_steps: int = param("-", "accepted + rejected steps per output interval", ge=1)
    dt: float = param("s", "RK4 step (integrator rk4 only)", gt=0)
    output_interval: float = param("s", "recorded samples", gt=0)
    threshold: float = param("rad", "max |theta_i - theta_i,ref| that counts as diverged", gt=0)
    t_pred_rtols: tuple[float, ...] = param(
        "-", "further rtol = atol pairs (each against 10x tighter) of t_pred's spread", gt=0,
        min_items=0,
    )  # fmt: skip
    t_pred_integrators: tuple[str, ...] = param(
        doc="integrators of the t_pred stage (each at every rtol pair)",
        choices=T_PRED_INTEGRATORS, distinct=True,
    )  # fmt: skip
    cases: tuple[str, ...] = param(
        doc="Table I rows",
        pattern=IVP_ID,
        pattern_message="unknown Table I case id {raw!r}",
        refs="ivp.cases",
    )
    conventions: tuple[str, ...] = param(doc="conventions", choices=CONVENTIONS, distinct=True)
    ftle_horizons: tuple[float, ...] = param("s", "FTLE horizons", gt=0)
    ftle_tol: float = param("-", "rtol = atol of the variational DOPRI5", **GRID_TOL)
    fmu_sample: int = param("-", "members per grid re-run through Arm3.fmu", ge=0)
    fmu_tol: float = param("-", "FMU rtol = atol of those re-runs", gt=0)
    agree: float = param("rad, rad/s", "floor of the allowed |FMU - member|", gt=0)
    agree_factor: float = param("-", "envelope factor of the allowed |FMU - member|", gt=0)
    confidence: float = param("-", "level of the Wilson intervals", gt=0, lt=1)
    mcap_members: int = param("-", "MCAP logs per group: worst (+ median, best)", ge=0)
    sample_salt: int = param("-", "second seed word of the FMU-sample draws", ge=0)
    curve_interval: float = param("s", "sample interval of the deviation curves", gt=0)
    mcap_interval: float = param("s", "frame interval of the grid MCAP logs", gt=0)
    initial: InitialGrid = param(doc="grid 1: initial conditions")
    torque: TorqueGrid = param(doc="grid 2: joint torques")
    body: BodyGrid = param(doc="grid 3: body parameters")
    bvp: BvpGrid = param(doc="grid 4: boundary conditions")

    def tolerances(self) -> arm3.Tolerances:
        """The members' ``arm3.Tolerances`` (built once, passed through to the C members)."""
        return arm3.Tolerances(rtol=self.rtol, atol=self.atol, max_steps=self.max_steps)

    def check(self, path: str) -> None:
        """Horizons and pulse edges on the output grid; FTLE horizons within grid 1."""
        step = self.output_interval
        for name, v in (
            ("initial.horizon", self.initial.horizon),
            ("torque.horizon", self.torque.horizon),
            ("body.horizon", self.body.horizon),
            ("torque.pulse_start", self.torque.pulse_start),
            ("torque.pulse_width", self.torque.pulse_width),
        ):
            _multiple(v, step, f"{path}.{name}")
        for i, h in enumerate(self.ftle_horizons):
            _multiple(h, step, f"{path}.ftle_horizons[{i}]")
            if h > self.initial.horizon:
                raise ParamsError(
                    f"{path}.ftle_horizons[{i}]", f"must be <= initial.horizon, got {h!r}"
                )
        if self.torque.pulse_start + self.torque.pulse_width > self.torque.horizon:
            raise ParamsError(f"{path}.torque.pulse_width", "the pulse must end within the horizon")


def _multiple(value: float, step: float, path: str) -> None:
    if abs(value / step - round(value / step)) > 1e-9:
        raise ParamsError(path, f"must be a whole multiple of {step!r} s, got {value!r}")
