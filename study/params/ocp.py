"""The ``ocp`` section: optimal throws and reaches, their replay and the closed loop
(``study.ocp``). Units: angles [rad], torques [N m], times [s], lengths [m], masses [kg]."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import arm3
from arm3.anthropometry import TABLES
from arm3.names import CONVENTIONS

from study.params.ivp import Vec3
from study.params.readers import BVP_ID, ParamsError
from study.params.schema import param

BODIES = ("paper", "adult")
# The transcription's fixed-step schemes (study.ocp.transcription.tableau): classical RK4
# and the order-8 propagator of DOP853.
SCHEMES = ("rk4", "rk8")
CLOSED_LOOP_FIELDS = ("m1", "m2", "m3", "L1", "L2", "L3", "z1", "z2", "z3", "I1", "I2", "I3")
Interval = tuple[float, float]


@dataclass(frozen=True, kw_only=True)
class IpoptSettings:
    """``ocp.ipopt``: IPOPT (CasADi's bundled build, MUMPS, one thread)."""

    tol: float = param("-", "IPOPT tol", gt=0)
    max_iter: int = param("-", "IPOPT max_iter", ge=1)


@dataclass(frozen=True, kw_only=True)
class AdultSettings:
    """``ocp.adult``: the anthropometric adult (``arm3.anthropometry.TABLES``)."""

    height: float = param("m", "body height", gt=0)
    mass: float = param("kg", "body mass", gt=0)
    table: str = param(doc="segment table", choices=tuple(TABLES))

    def check(self, path: str) -> None:
        try:
            self.body()
        except ValueError as exc:
            raise ParamsError(path, str(exc)) from None

    def body(self) -> arm3.ArmParameters:
        """The adult's arm: ``arm3.ArmParameters.from_anthropometry(height, mass, table=)``."""
        return arm3.ArmParameters.from_anthropometry(self.height, self.mass, table=self.table)


@dataclass(frozen=True, kw_only=True)
class BallSettings:
    """``ocp.throw.ball``: the ball carried at the grip point and its flight (study.ocp.ball)."""

    mass: float = param("kg", "ball mass (0: a massless point)", ge=0)
    grip: float = param("-", "ball centre at grip * L3 from the wrist", ge=0, le=1)
    diameter: float = param("m", "ball diameter", gt=0)
    drag_coefficient: float = param("-", "quadratic drag coefficient C_d (0: vacuum)", ge=0)
    air_density: float = param("kg/m^3", "air density", gt=0)

    def check(self, path: str) -> None:
        if self.mass == 0 and self.drag_coefficient > 0:
            raise ParamsError(path + ".mass", "must be > 0 when drag_coefficient > 0")


@dataclass(frozen=True, kw_only=True)
class MultistartSettings:
    """``ocp.throw.multistart``: the seeded multistart of the main throw."""

    starts: int = param("-", "starts per body (start 0: at rest, zero torque)", ge=1)
    seed: int = param("-", "numpy Generator seed; start i draws from default_rng([seed, i])", ge=0)
    within: float = param("-", "a start is at the best when within this relative objective", gt=0)
    distinct: float = param("-", "optima closer than this relative objective are one", gt=0)


@dataclass(frozen=True, kw_only=True)
class ThrowSettings:
    """``ocp.throw``: the maximum-range throw (hanging convention, start at rest)."""

    bodies: tuple[str, ...] = param(doc="bodies thrown with", choices=BODIES, distinct=True)
    theta0: Vec3 = param("rad", "the cocked start posture")
    tau_flexion: Vec3 = param("N m", "bound of tau_i > 0 (flexion), shoulder/elbow/wrist", gt=0)
    tau_extension: Vec3 = param("N m", "bound of -tau_i (extension), shoulder/elbow/wrist", gt=0)
    flexion_sources: tuple[str, str, str] = param(doc="citation of each tau_flexion value")
    extension_sources: tuple[str, str, str] = param(doc="citation of each tau_extension value")
    shoulder: Interval = param("rad", "range of theta1", increasing=True)
    elbow: Interval = param("rad", "range of theta2 - theta1", increasing=True)
    wrist: Interval = param("rad", "range of theta3 - theta2", increasing=True)
    release: Interval = param("s", "interval of the free release time T", gt=0, increasing=True)
    shoulder_height: float = param("m", "shoulder height above the ground", gt=0)
    clearance: float = param("m", "the ball leaves at least this high above the ground", gt=0)
    effort_weight: float = param("m/(N^2 m^2 s)", "weight of int |tau|^2 dt", ge=0)
    intervals: int = param("-", "control intervals (= FMU communication steps)", ge=2)
    substeps: int = param("-", "level-0 steps of refine.schemes[0] per interval", ge=1)
    flight_steps: int = param("-", "RK4 steps of the ball's flight in the NLP", ge=1)
    ball: BallSettings = param(doc="the ball")
    vacuum_row: bool = param(doc="also optimise the throw in vacuum (C_d = 0), a comparison row")
    multistart: MultistartSettings = param(doc="the seeded multistart")
    release_offsets: tuple[float, ...] = param("s", "release-timing offsets +-dT", gt=0)


@dataclass(frozen=True, kw_only=True)
class ReachSettings:
    """``ocp.reach``: minimum-effort reaches between Table II boundary postures at rest."""

    cases: tuple[str, ...] = param(
        doc="Table II rows",
        pattern=BVP_ID,
        pattern_message="not a Table II case id: {raw!r}",
        refs="bvp.cases",
    )
    conventions: tuple[str, ...] = param(doc="conventions", choices=CONVENTIONS, distinct=True)
    intervals: int = param("-", "control intervals", ge=2)
    max_substep: float = param("s", "level 0: ceil(h / max_substep) steps per interval", gt=0)
    elbow: Interval = param("rad", "range of theta2 - theta1", increasing=True)
    wrist: Interval = param("rad", "range of theta3 - theta2", increasing=True)
    omega_max: float = param("rad/s", "bound on every |omega_i|", gt=0)


@dataclass(frozen=True, kw_only=True)
class RefineSettings:
    """``ocp.refine``: the transcription's scheme and its error-driven mesh refinement."""

    schemes: tuple[str, ...] = param(
        doc="scheme of level 0, 1, ...", choices=SCHEMES, distinct=True
    )
    levels: int = param("-", "solves per problem at most", ge=1)
    stop_fraction: float = param("-", "goal = this x replay.target", gt=0, le=1)
    max_substeps: int = param("-", "cap on one interval's substeps", ge=1)
    defect_tol: float = param("-", "rtol = atol of the interval defects (compiled DOPRI5)", gt=0)


@dataclass(frozen=True, kw_only=True)
class ReplaySettings:
    """``ocp.replay``: the independent checks of every optimum."""

    fmu_tol: float = param("-", "Arm3.fmu rtol = atol of the replay", gt=0)
    reint_tol: float = param("-", "rtol = atol of the scipy DOP853 re-integration", gt=0)
    target: float = param("rad", "required max |theta_FMU(T) - theta_OCP(T)| (hanging)", gt=0)
    upright_delta: float = param("rad", "initial-angle offset of the upright replay", gt=0)
    ftle_horizon: float = param("s", "horizon of that divergence rate and of the FTLE", gt=0)
    ftle_tol: float = param("-", "rtol = atol of the FTLE's variational DOPRI5", gt=0)
    dense_spacing: float = param("s", "largest spacing of the dense check", gt=0, le=1e-3)
    angle_tol: float = param("rad", "allowed dense joint-limit violation", gt=0)
    bound_tol: float = param("-", "allowed dense bound violation, relative to the bound", gt=0)
    dense_levels: int = param("-", "re-solves doubling the substeps where the dense check fails",
                              ge=0)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class ClosedLoopSettings:
    """``ocp.closed_loop``: the tracker's gains and the sensitivity members."""

    body: str = param(doc="the throw tracked", choices=BODIES)
    Kp: Vec3 = param("N m/rad", "proportional gains", ge=0)
    Kd: Vec3 = param("N m s/rad", "derivative gains", ge=0)
    match_tol: float = param("-", "required relative |closed loop - OCP|", gt=0)
    seed: int = param("-", "numpy Generator seed of the members", ge=0)
    body_fields: tuple[str, ...] = param(
        doc="scaled fields", choices=CLOSED_LOOP_FIELDS, distinct=True
    )
    body_rel: tuple[float, ...] = param("-", "relative spreads", gt=0)
    body_samples: int = param("-", "members per rel", ge=1)
    torque_amplitudes: tuple[float, ...] = param("N m", "constant disturbances", gt=0)
    initial_deltas: tuple[float, ...] = param("rad, rad/s", "|y0 perturbation|", gt=0)
    initial_samples: int = param("-", "members per delta", ge=1)
    seeds: int = param("-", "seeds of every member group (seed s: default_rng([seed, s]))", ge=1)
    confidence: float = param("-", "level of the t-intervals across seeds", gt=0, lt=1)
    check_delta: float = param("rad, rad/s", "|y0 offset| of the feedback check in libcosim",
                               gt=0)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class MuscleSspSettings:
    """``ocp.muscles.ssp``: data/ssp/throw_muscles.ssp (Arm3Native + ArmMuscles +
    ArmMusclesController) run as a file in libcosim."""

    step: float = param("s", "largest communication step (h / ceil(h / step))", gt=0, le=1e-3)
    Kp: Vec3 = param("1/rad", "proportional gains of the excitation controller", ge=0)
    Kd: Vec3 = param("s/rad", "derivative gains of the excitation controller", ge=0)
    match_tol: float = param("-", "required relative |SSP release speed - OCP|", gt=0)
    fmu_tol: float = param("-", "rtol = atol of the native arm's and muscles' integrators", gt=0)


@dataclass(frozen=True, kw_only=True)
class MuscleSettings:
    """``ocp.muscles``: the muscle-driven maximum-range throw (``study.ocp.muscle_throw``):
    the start posture, ranges, release interval and ball of ``ocp.throw``."""

    muscle_set: str = param(doc="muscle-set file, relative to the repository",
                            pattern=re.compile(r"^[^/].*\.yaml$"),
                            pattern_message="must be a relative *.yaml path")  # fmt: skip
    tendon: str = param(doc="rigid: every tendon rigid; as_set: the file's compliant tendons",
                        choices=("rigid", "as_set"))  # fmt: skip
    body: str = param(doc="the body (the muscle set is adult data)", choices=("adult",))
    effort_weight: float = param("m/s", "weight of int sum_m e_m^2 dt", ge=0)
    intervals: int = param("-", "control intervals (excitations piecewise constant)", ge=2)
    substeps: int = param("-", "RK4 steps per interval", ge=1)
    hessian: str = param(doc="IPOPT's Hessian", choices=("exact", "limited-memory"))
    history: int = param("-", "IPOPT limited_memory_max_history (limited-memory only)", ge=1)
    max_iter: int = param("-", "IPOPT max_iter of the muscle throw", ge=1)
    multistart: MultistartSettings = param(doc="the seeded multistart")
    ssp: MuscleSspSettings = param(doc="the muscle SSP")

    def check(self, path: str) -> None:
        if not Path(self.muscle_set).is_file():
            raise ParamsError(f"{path}.muscle_set", f"no such muscle-set file {self.muscle_set!r}")


QUANTITIES = ("ball_speed", "shoulder_rate", "elbow_rate", "wrist_rate", "shoulder_torque",
              "elbow_torque", "wrist_torque")  # fmt: skip
STATUSES = ("checked", "secondary", "unverified")  # docs/throw_literature.md's status column


@dataclass(frozen=True, kw_only=True)
class Literature:
    """A published value for the plausibility table (docs/throw_literature.md): the range
    [low, high] of ``quantity`` (ball_speed [m/s], *_rate [deg/s], *_torque [N m])."""

    name: str = param(from_key=True)
    quantity: str = param(doc="the model quantity it is set beside", choices=QUANTITIES)
    low: float = param("m/s | deg/s | N m", "lowest reported value (a mean: low = high)", gt=0)
    high: float = param("m/s | deg/s | N m", "highest reported value", gt=0)
    task: str = param(doc="who threw what")
    measured: str = param(doc="what exactly was measured (axis, method)")
    comparable: bool = param(doc="the same rotation or speed as the model's quantity")
    source: str = param(doc="the citation")
    status: str = param(doc="how far it was checked", choices=STATUSES)

    def check(self, path: str) -> None:
        if self.high < self.low:
            raise ParamsError(path + ".high", f"must be >= low ({self.low}), got {self.high}")


@dataclass(frozen=True, kw_only=True)
class OcpSettings:
    """``ocp``: IPOPT options, the adult body, the problems, the replay, the closed loop."""

    ipopt: IpoptSettings = param(doc="the NLP solver")
    round_digits: int = param("-", "significant digits of every stored float", ge=1)
    workers: int = param("-", "spawned processes, one problem per task", ge=1)
    executor: str = param(doc="local (spawned processes) or dask (a LocalCluster)",
                          choices=("local", "dask"))  # fmt: skip
    adult: AdultSettings = param(doc="the anthropometric adult")
    throw: ThrowSettings = param(doc="the maximum-range throw")
    reach: ReachSettings = param(doc="the minimum-effort reaches")
    refine: RefineSettings = param(doc="the mesh refinement")
    replay: ReplaySettings = param(doc="the checks")
    paper_body_source: str = param(doc="the paper's source of its arm's segment values")
    closed_loop: ClosedLoopSettings = param(doc="arm + tracker FMUs (data/ssp/throw.ssp)")
    muscles: MuscleSettings = param(doc="the muscle-driven throw")
    literature: tuple[Literature, ...] = param(doc="published values, plausibility", keyed=True)
