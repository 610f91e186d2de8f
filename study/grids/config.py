"""The ``grids`` section of ``params.yaml``: validated into frozen dataclasses.

``validate_grids(raw, path)`` follows the ``study.config.SECTIONS`` contract: it returns a
``GridsSettings`` or raises ``study.config.ParamsError`` naming the full key path
(``grids.initial.deltas.count``). Units: times [s], angles [rad], torques [N m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

EXECUTORS = ("local", "dask")
TORQUE_KINDS = ("constant", "pulse")
BODY_FIELDS = ("m1", "m2", "m3", "L1", "L2", "L3", "z1", "z2", "z3")
BVP_METHODS = ("collocation", "shooting")


@dataclass(frozen=True)
class LogRange:
    """``count`` values log-spaced from ``min`` to ``max`` (both > 0, inclusive)."""

    min: float
    max: float
    count: int

    def values(self) -> tuple[float, ...]:
        """The values, ascending; one value ``min`` when count == 1."""
        if self.count == 1:
            return (self.min,)
        a, b = math.log10(self.min), math.log10(self.max)
        return tuple(10 ** (a + (b - a) * i / (self.count - 1)) for i in range(self.count))


@dataclass(frozen=True)
class InitialGrid:
    """Grid 1: y0 + delta * d for ``directions`` seeded random unit vectors d in R^6."""

    horizon: float
    deltas: LogRange
    directions: int


@dataclass(frozen=True)
class TorqueGrid:
    """Grid 2: one joint at a time, constant or pulse torque of +-amplitude [N m]."""

    horizon: float
    amplitudes: LogRange
    joints: tuple[int, ...]
    kinds: tuple[str, ...]
    signs: tuple[float, ...]
    pulse_start: float
    pulse_width: float


@dataclass(frozen=True)
class BodyGrid:
    """Grid 3: each field of ``fields`` scaled by (1 + rel * u), u uniform in [-1, 1]."""

    horizon: float
    fields: tuple[str, ...]
    rel: tuple[float, ...]
    samples: int


@dataclass(frozen=True)
class BvpGrid:
    """Grid 4: Table II cases with Tf and thetaf perturbed, several methods and guesses."""

    cases: tuple[str, ...]
    tf: tuple[float, ...]
    thetaf_deltas: tuple[float, ...]
    phases: tuple[int, ...]
    shooting_tf: tuple[float, ...]
    collocation_guesses: tuple[tuple[float, float, float], ...]
    shooting_guess_omega: tuple[float, float, float]
    branch_tol: float


@dataclass(frozen=True)
class GridsSettings:
    """``grids``: the shared engine settings and the four grids."""

    seed: int
    executor: str
    workers: int
    dask_address: str | None
    chunk: int
    dt: float
    output_interval: float
    threshold: float
    cases: tuple[str, ...]
    conventions: tuple[str, ...]
    ftle_horizons: tuple[float, ...]
    fmu_sample: int
    fmu_horizon: float
    fmu_tol: float
    agree: float
    mcap_members: int
    initial: InitialGrid
    torque: TorqueGrid
    body: BodyGrid
    bvp: BvpGrid


def _c():
    # Imported lazily: study.config imports this module to register the section.
    from study import config

    return config


def _numbers(raw: Any, path: str, *, positive: bool = False, nonneg: bool = False) -> tuple:
    c = _c()
    if not isinstance(raw, list) or not raw:
        raise c.ParamsError(path, f"must be a non-empty list, got {raw!r}")
    return tuple(
        c.number(v, f"{path}[{i}]", positive=positive, nonneg=nonneg) for i, v in enumerate(raw)
    )


def _multiple(value: float, step: float, path: str) -> None:
    if abs(value / step - round(value / step)) > 1e-9:
        raise _c().ParamsError(path, f"must be a whole multiple of {step!r} s, got {value!r}")


def _logrange(raw: Any, path: str) -> LogRange:
    c = _c()
    raw = c.mapping(raw, path, {"min", "max", "count"}, {"min", "max", "count"})
    lo = c.number(raw["min"], f"{path}.min", positive=True)
    hi = c.number(raw["max"], f"{path}.max", positive=True)
    if hi < lo:
        raise c.ParamsError(f"{path}.max", f"must be >= min = {lo!r}, got {hi!r}")
    return LogRange(lo, hi, c.integer(raw["count"], f"{path}.count", minimum=1))


def _initial(raw: Any, path: str) -> InitialGrid:
    c = _c()
    raw = c.mapping(raw, path, {"horizon", "deltas", "directions"}, {"deltas", "directions"})
    return InitialGrid(
        horizon=c.number(raw.get("horizon", 5.0), f"{path}.horizon", positive=True),
        deltas=_logrange(raw["deltas"], f"{path}.deltas"),
        directions=c.integer(raw["directions"], f"{path}.directions", minimum=1),
    )


def _torque(raw: Any, path: str) -> TorqueGrid:
    c = _c()
    keys = {"horizon", "amplitudes", "joints", "kinds", "signs", "pulse_start", "pulse_width"}
    raw = c.mapping(raw, path, keys, {"amplitudes"})
    joints = raw.get("joints", [1, 2, 3])
    if not isinstance(joints, list) or not joints:
        raise c.ParamsError(f"{path}.joints", f"must be a non-empty list, got {joints!r}")
    for i, j in enumerate(joints):
        if j not in (1, 2, 3) or isinstance(j, bool):
            raise c.ParamsError(f"{path}.joints[{i}]", f"must be 1, 2 or 3, got {j!r}")
    signs = _numbers(raw.get("signs", [1, -1]), f"{path}.signs")
    for i, s in enumerate(signs):
        if s not in (1.0, -1.0):
            raise c.ParamsError(f"{path}.signs[{i}]", f"must be 1 or -1, got {s!r}")
    return TorqueGrid(
        horizon=c.number(raw.get("horizon", 2.0), f"{path}.horizon", positive=True),
        amplitudes=_logrange(raw["amplitudes"], f"{path}.amplitudes"),
        joints=tuple(int(j) for j in joints),
        kinds=c.str_list(raw.get("kinds", list(TORQUE_KINDS)), f"{path}.kinds", TORQUE_KINDS),
        signs=signs,
        pulse_start=c.number(raw.get("pulse_start", 0.0), f"{path}.pulse_start", nonneg=True),
        pulse_width=c.number(raw.get("pulse_width", 0.1), f"{path}.pulse_width", positive=True),
    )


def _body(raw: Any, path: str) -> BodyGrid:
    c = _c()
    raw = c.mapping(raw, path, {"horizon", "fields", "rel", "samples"}, {"rel", "samples"})
    rel = _numbers(raw["rel"], f"{path}.rel", positive=True)
    for i, r in enumerate(rel):
        if r >= 0.5:
            raise c.ParamsError(f"{path}.rel[{i}]", f"must be < 0.5 (a few percent), got {r!r}")
    return BodyGrid(
        horizon=c.number(raw.get("horizon", 2.0), f"{path}.horizon", positive=True),
        fields=c.str_list(raw.get("fields", list(BODY_FIELDS)), f"{path}.fields", BODY_FIELDS),
        rel=rel,
        samples=c.integer(raw["samples"], f"{path}.samples", minimum=1),
    )


def _bvp(raw: Any, path: str) -> BvpGrid:
    c = _c()
    keys = {
        "cases",
        "tf",
        "thetaf_deltas",
        "phases",
        "shooting_tf",
        "collocation_guesses",
        "shooting_guess_omega",
        "branch_tol",
    }
    raw = c.mapping(raw, path, keys, {"cases", "tf"})
    cases = raw["cases"]
    if not isinstance(cases, list) or not cases:
        raise c.ParamsError(f"{path}.cases", f"must be a non-empty list, got {cases!r}")
    for i, case in enumerate(cases):
        if not c.BVP_ID.match(str(case)):
            raise c.ParamsError(f"{path}.cases[{i}]", f"unknown Table II case id {case!r}")
    guesses = raw.get("collocation_guesses", [[1, 1, 1]])
    if not isinstance(guesses, list) or not guesses:
        raise c.ParamsError(f"{path}.collocation_guesses", f"must be a non-empty list: {guesses!r}")
    phases = raw.get("phases", [1, 4, 16])
    if not isinstance(phases, list) or not phases:
        raise c.ParamsError(f"{path}.phases", f"must be a non-empty list, got {phases!r}")
    return BvpGrid(
        cases=tuple(str(x) for x in cases),
        tf=_numbers(raw["tf"], f"{path}.tf", positive=True),
        thetaf_deltas=_numbers(
            raw.get("thetaf_deltas", [0.0]), f"{path}.thetaf_deltas", nonneg=True
        ),
        phases=tuple(c.integer(v, f"{path}.phases[{i}]", minimum=1) for i, v in enumerate(phases)),
        shooting_tf=_numbers(raw.get("shooting_tf", [1.0]), f"{path}.shooting_tf", positive=True),
        collocation_guesses=tuple(
            c.vector3(g, f"{path}.collocation_guesses[{i}]") for i, g in enumerate(guesses)
        ),
        shooting_guess_omega=c.vector3(
            raw.get("shooting_guess_omega", [1, 1, 1]), f"{path}.shooting_guess_omega"
        ),
        branch_tol=c.number(raw.get("branch_tol", 0.05), f"{path}.branch_tol", positive=True),
    )


_KEYS = {
    "seed",
    "executor",
    "workers",
    "dask_address",
    "chunk",
    "dt",
    "output_interval",
    "threshold",
    "cases",
    "conventions",
    "ftle_horizons",
    "fmu_sample",
    "fmu_horizon",
    "fmu_tol",
    "agree",
    "mcap_members",
    "initial",
    "torque",
    "body",
    "bvp",
}


def validate_grids(raw: Any, path: str = "grids") -> GridsSettings:
    """Validate the raw ``grids`` mapping; raises ``ParamsError`` naming the key path."""
    c = _c()
    raw = c.mapping(raw, path, _KEYS, {"initial", "torque", "body", "bvp"})
    cases = raw.get("cases", ["I-1", "I-2", "I-3", "I-4"])
    if not isinstance(cases, list) or not cases:
        raise c.ParamsError(f"{path}.cases", f"must be a non-empty list, got {cases!r}")
    for i, case in enumerate(cases):
        if not c.IVP_ID.match(str(case)):
            raise c.ParamsError(f"{path}.cases[{i}]", f"unknown Table I case id {case!r}")
    address = raw.get("dask_address")
    if address is not None and not isinstance(address, str):
        raise c.ParamsError(f"{path}.dask_address", f"must be a string or null, got {address!r}")
    out = GridsSettings(
        seed=c.integer(raw.get("seed", 0), f"{path}.seed", minimum=0),
        executor=c.choice(raw.get("executor", "local"), f"{path}.executor", EXECUTORS),
        workers=c.integer(raw.get("workers", 2), f"{path}.workers", minimum=1),
        dask_address=address,
        chunk=c.integer(raw.get("chunk", 512), f"{path}.chunk", minimum=1),
        dt=c.number(raw.get("dt", 1e-3), f"{path}.dt", positive=True),
        output_interval=c.number(
            raw.get("output_interval", 0.01), f"{path}.output_interval", positive=True
        ),
        threshold=c.number(raw.get("threshold", 0.1), f"{path}.threshold", positive=True),
        cases=tuple(str(x) for x in cases),
        conventions=c.str_list(
            raw.get("conventions", ["upright", "hanging"]),
            f"{path}.conventions",
            ("upright", "hanging"),
        ),
        ftle_horizons=_numbers(
            raw.get("ftle_horizons", [0.5, 1, 2, 5]), f"{path}.ftle_horizons", positive=True
        ),
        fmu_sample=c.integer(raw.get("fmu_sample", 20), f"{path}.fmu_sample", minimum=0),
        fmu_horizon=c.number(raw.get("fmu_horizon", 1.0), f"{path}.fmu_horizon", positive=True),
        fmu_tol=c.number(raw.get("fmu_tol", 1e-12), f"{path}.fmu_tol", positive=True),
        agree=c.number(raw.get("agree", 1e-8), f"{path}.agree", positive=True),
        mcap_members=c.integer(raw.get("mcap_members", 3), f"{path}.mcap_members", minimum=0),
        initial=_initial(raw["initial"], f"{path}.initial"),
        torque=_torque(raw["torque"], f"{path}.torque"),
        body=_body(raw["body"], f"{path}.body"),
        bvp=_bvp(raw["bvp"], f"{path}.bvp"),
    )
    step = out.output_interval
    for name, value in (
        ("initial.horizon", out.initial.horizon),
        ("torque.horizon", out.torque.horizon),
        ("body.horizon", out.body.horizon),
        ("torque.pulse_start", out.torque.pulse_start),
        ("torque.pulse_width", out.torque.pulse_width),
        ("fmu_horizon", out.fmu_horizon),
    ):
        _multiple(value, step, f"{path}.{name}")
    for i, h in enumerate(out.ftle_horizons):
        _multiple(h, step, f"{path}.ftle_horizons[{i}]")
        if h > out.initial.horizon:
            raise c.ParamsError(
                f"{path}.ftle_horizons[{i}]", f"must be <= initial.horizon, got {h!r}"
            )
    if out.torque.pulse_start + out.torque.pulse_width > out.torque.horizon:
        raise c.ParamsError(f"{path}.torque.pulse_width", "the pulse must end within the horizon")
    return out
