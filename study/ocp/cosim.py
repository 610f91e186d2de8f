"""Closed-loop co-simulation of the optimal throw: the arm FMU + a joint tracker FMU.

``data/ssp/throw.ssp`` holds the native pair, Arm3Native (FMI 2 CS, built by the fmu stage)
and Arm3TrackerNative (``arm3_fmu.native.tracker``): no host Python is needed to run it. The
pythonfmu pair (Arm3.fmu + Arm3Tracker.fmu, a second implementation of the same arm and
law) runs in the fmpy loop as a cross-check.

``write_ssp`` writes an SSP 1.0 archive (``SystemStructure.ssd`` with both FMUs in
``resources/``, the six measurement connections arm -> tracker, the three torque
connections tracker -> arm, and the arm's parameters as an inline SSD ParameterBinding).

Two masters run it with the same fixed communication step h (an integer number of
nanoseconds, libcosim's time unit) and the same initialisation: the arm's initial outputs
are handed to the tracker's inputs before the tracker leaves initialization, and every
step transfers outputs after all FMUs stepped (Jacobi):

- ``run_libcosim``: OSP libcosim (``libcosimpy``) running the .ssp file as it stands
  (``ssp_run.py``, a fresh interpreter, nothing set through its API);
- ``run_fmpy``: our own fmpy loop.

``fmpy.ssp`` is not used: it reads an SSV Boolean ``"false"`` as True (it compares the
string with 0.0), ignores SSD parameter bindings, starts connectors at 0 (so the first two
steps run without the connected input) and accumulates ``time += step``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pandas as pd
from arm3.names import INPUT_NAMES, STATE_NAMES

from study.ocp import ssp_run

ARM, TRACKER = "arm", "tracker"
# The standalone libcosim runner, run by path in a fresh interpreter (no project code).
SSP_RUN = Path(ssp_run.__file__)
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


@dataclass(frozen=True)
class LoopRun:
    """t (n,) [s]; y (n, 6) arm states; tau (n, 3) tracker outputs [N m]; status; message."""

    t: np.ndarray
    y: np.ndarray
    tau: np.ndarray
    status: str
    message: str


OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
# SSP units of the connectors, as SI base-unit exponents (SSP 1.0 ssc:BaseUnit).
UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N.m": {"kg": 1, "m": 2, "s": -2}}


def _unit_of(name: str) -> str:
    """The SSP unit of an arm state or torque connector."""
    return {"theta": "rad", "omega": "rad/s", "tau": "N.m"}[name.rstrip("0123456789")]


def _connector(name: str, kind: str) -> str:
    return (
        f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real unit="{_unit_of(name)}"/>'
        "</ssd:Connector>"
    )


def units_xml(units: dict = UNITS) -> str:
    """The SSD's ``<ssd:Units>``: each unit of ``units`` (name -> SI base exponents)."""
    units = "".join(
        f'<ssc:Unit name="{u}"><ssc:BaseUnit '
        + " ".join(f'{k}="{v}"' for k, v in base.items())
        + "/></ssc:Unit>"
        for u, base in units.items()
    )
    return f"<ssd:Units>{units}</ssd:Units>"


def connections_xml(conns) -> str:
    """The SSD connections of ``conns``: (start element, connector, end element, connector)."""
    return "".join(
        f'<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" '
        f'endConnector="{d}"/>'
        for a, b, c, d in conns
    )


def experiment_xml(stop_time: float, step: float) -> str:
    """DefaultExperiment with OSP's fixed-step annotation: libcosim takes its step from it."""
    return (
        f'<ssd:DefaultExperiment startTime="0.0" stopTime="{float(stop_time)!r}">'
        '<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
        f'<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{float(step)!r}"/>'
        "</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"
    )


def ssd_xml(
    arm_start: dict,
    stop_time: float,
    step: float,
    tracker_start: dict | None = None,
    sources: tuple[str, str] = ("Arm3.fmu", "Arm3Tracker.fmu"),
) -> str:
    """SystemStructure.ssd text: stop time and communication step [s] in its
    DefaultExperiment, units on every connector. ``arm_start``: the arm's start values
    (name -> float|bool), bound as an inline parameter set, the states through the FMU's
    initial-state parameters ``theta1_0`` ... ``omega3_0`` (an SSP tool binds parameters,
    not the start values of outputs); ``tracker_start`` likewise for the tracker (gains,
    bounds); ``sources``: the arm's and the tracker's file names in ``resources/``."""
    arm_start = {(f"{k}_0" if k in STATE_NAMES else k): v for k, v in arm_start.items()}

    def pset(values: dict) -> str:
        rows = []
        for k, v in values.items():
            if isinstance(v, bool):
                rows.append(
                    f'<ssv:Parameter name={quoteattr(k)}><ssv:Boolean value="'
                    f'{"true" if v else "false"}"/></ssv:Parameter>'
                )
            else:
                rows.append(
                    f'<ssv:Parameter name={quoteattr(k)}><ssv:Real value="{float(v)!r}"/>'
                    "</ssv:Parameter>"
                )
        return (
            "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
            f'<ssv:ParameterSet version="1.0" name="start"><ssv:Parameters>{"".join(rows)}'
            "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
            "</ssd:ParameterBindings>"
        )

    arm_conns = "".join(
        [_connector(n, "output") for n in STATE_NAMES]
        + [_connector(n, "input") for n in INPUT_NAMES]
    )
    trk_conns = "".join(
        [_connector(n, "input") for n in STATE_NAMES]
        + [_connector(n, "output") for n in INPUT_NAMES]
    )
    conns = [(ARM, n, TRACKER, n) for n in STATE_NAMES] + [
        (TRACKER, n, ARM, n) for n in INPUT_NAMES
    ]
    conn_xml = connections_xml(conns)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}" '
        f'xmlns:ssv="{SSV_NS}" xmlns:osp="{OSP_NS}" version="1.0" name="throw">'
        '<ssd:System name="throw"><ssd:Elements>'
        f'<ssd:Component name="{ARM}" source="resources/{sources[0]}" '
        f'type="application/x-fmu-sharedlibrary"><ssd:Connectors>{arm_conns}</ssd:Connectors>'
        f"{pset(arm_start)}</ssd:Component>"
        f'<ssd:Component name="{TRACKER}" source="resources/{sources[1]}" '
        f'type="application/x-fmu-sharedlibrary"><ssd:Connectors>{trk_conns}</ssd:Connectors>'
        f"{pset(tracker_start or {})}</ssd:Component>"
        f"</ssd:Elements><ssd:Connections>{conn_xml}</ssd:Connections></ssd:System>"
        f"{units_xml()}{experiment_xml(stop_time, step)}"
        "</ssd:SystemStructureDescription>\n"
    )


def write_ssp(
    path: str | Path,
    arm_fmu,
    tracker_fmu,
    arm_start: dict,
    stop_time: float,
    step: float,
    tracker_start=None,
) -> Path:
    """Write the SSP archive at ``path`` (deterministic zip: sorted, fixed timestamps) with
    both FMUs under their own file names in ``resources/``; ``stop_time``, ``step`` [s] as
    in ``ssd_xml``."""

    arm_fmu, tracker_fmu = Path(arm_fmu), Path(tracker_fmu)
    if arm_fmu.name == tracker_fmu.name:
        raise ValueError(f"the arm and the tracker share the file name {arm_fmu.name!r}")
    sources = (arm_fmu.name, tracker_fmu.name)
    ssd = ssd_xml(arm_start, stop_time, step, tracker_start, sources)
    return write_archive(path, ssd, {sources[0]: arm_fmu, sources[1]: tracker_fmu})


def write_archive(path: str | Path, ssd: str, fmus: dict) -> Path:
    """The SSP archive at ``path``: ``SystemStructure.ssd`` and ``fmus`` (name under
    resources/ -> FMU path), a deterministic zip (sorted, fixed timestamps), written
    atomically."""
    from study.io import atomic_path

    entries = {"SystemStructure.ssd": ssd.encode()}
    entries.update({f"resources/{k}": Path(v).read_bytes() for k, v in fmus.items()})
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for name in sorted(entries):
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                z.writestr(info, entries[name])
    return Path(path)


def set_starts(fmu, by_name: dict, values: dict) -> None:
    """Set start values on an fmpy FMU2Slave by variable type (Real or Boolean)."""
    for name, value in values.items():
        v = by_name[name]
        if v.type == "Boolean":
            fmu.setBoolean([v.valueReference], [bool(value)])
        else:
            fmu.setReal([v.valueReference], [float(value)])


def step_ns(h: float) -> int:
    """The communication step h [s] in whole nanoseconds (libcosim's time resolution)."""
    return max(1, int(round(h * 1e9)))


def run_ssp_file(ssp_path) -> dict:
    """Run an .ssp file in libcosim as it stands: ``ssp_run.py`` in a fresh interpreter that
    imports libcosimpy only (step, stop time, start state and gains all from the SSD). Its
    JSON result (status, message, t, values); without one (the interpreter died), status
    "error" with its last stderr line and no values."""
    with tempfile.TemporaryDirectory(prefix="arm3_ssp_") as tmp:
        dest = Path(tmp) / "run.json"
        proc = subprocess.run(
            [sys.executable, str(SSP_RUN), str(Path(ssp_path).resolve()), str(dest)],
            capture_output=True, text=True, cwd=tmp,
        )  # fmt: skip
        if not dest.exists():
            msg = proc.stderr.strip().splitlines()[-1:] or [f"exit {proc.returncode}"]
            return {"status": "error", "message": msg[0], "t": [], "values": {}}
        return json.loads(dest.read_text())


def run_libcosim(ssp_path) -> LoopRun:
    """``run_ssp_file`` on throw.ssp: the arm's states and the tracker's torques after every
    step."""
    out = run_ssp_file(ssp_path)
    v = out["values"]
    if not v:
        return LoopRun(np.empty(0), np.empty((0, 6)), np.empty((0, 3)), "error", out["message"])

    def cols(comp: str, names) -> np.ndarray:  # (n_steps, len(names))
        return np.array([v[f"{comp}.{n}"] for n in names], float).T

    return LoopRun(np.array(out["t"]), cols(ARM, STATE_NAMES), cols(TRACKER, INPUT_NAMES),
                   out["status"], out["message"])  # fmt: skip


def run_fmpy(
    arm_fmu,
    tracker_fmu,
    arm_start: dict,
    tracker_start: dict,
    h: float,
    n_steps: int,
    *,
    disturb=None,
):
    """The same system in our own fixed-step fmpy loop (Jacobi, like libcosim).

    ``disturb`` (3,) [N m], if given, is added to the tracker's torque on its way to the arm:
    a constant actuator error entered in the master, where a wrapper FMU would cost a build.
    The recorded ``tau`` is the tracker's output."""
    d = None if disturb is None else list(disturb)

    def to_arm(tau):
        return tau if d is None else [a + b for a, b in zip(tau, d)]

    log: list = []
    insts = {}
    try:
        for key, path, start in ((ARM, arm_fmu, arm_start), (TRACKER, tracker_fmu, tracker_start)):
            insts[key] = _initializing(key, path, start, log)
        ts, ys, taus = _jacobi(insts[ARM], insts[TRACKER], step_ns(h) * 1e-9, n_steps, to_arm)
        status, message = "ok", ""
    except Exception as exc:
        errors = [m for s, m in log if s >= 3]
        status, message = "error", "; ".join(errors) or str(exc)
        ts, ys, taus = [], [], []
    finally:
        for f, _ in insts.values():
            try:
                f.terminate()
                f.freeInstance()
            except Exception:
                pass
    return LoopRun(
        np.array(ts), np.array(ys).reshape(-1, 6), np.array(taus).reshape(-1, 3), status, message
    )


def _initializing(key: str, path, start: dict, log: list):
    """An fmpy FMU2Slave of ``path`` named ``key``, its start values set, in initialization
    mode (messages appended to ``log``); with its value references by name."""
    from arm3_fmu.run import extracted, logging_callbacks
    from fmpy.fmi2 import FMU2Slave

    unzip, md = extracted(path)
    by_name = {v.name: v for v in md.modelVariables}
    f = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzip,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=key,
    )
    f.instantiate(callbacks=logging_callbacks(log), loggingOn=True)
    f.setupExperiment(startTime=0.0)
    set_starts(f, by_name, start)
    f.enterInitializationMode()
    return f, {n: v.valueReference for n, v in by_name.items()}


def _jacobi(arm_inst, trk_inst, hs: float, n_steps: int, to_arm):
    """The arm's initial outputs handed to the tracker before it leaves initialization, then
    ``n_steps`` Jacobi steps of ``hs`` [s], outputs transferred after both FMUs stepped
    (``to_arm``: the tracker's torque as the arm receives it). Returns t, y, tau lists."""
    (arm, av), (trk, tv) = arm_inst, trk_inst
    yv = [av[n] for n in STATE_NAMES]
    arm.exitInitializationMode()
    trk.setReal([tv[n] for n in STATE_NAMES], arm.getReal(yv))
    trk.exitInitializationMode()
    tau_out = [tv[n] for n in INPUT_NAMES]
    tau_in = [av[n] for n in INPUT_NAMES]
    meas_in = [tv[n] for n in STATE_NAMES]
    arm.setReal(tau_in, to_arm(trk.getReal(tau_out)))
    ts, ys, taus = [], [], []
    for k in range(n_steps):
        t = k * hs
        arm.doStep(currentCommunicationPoint=t, communicationStepSize=hs)
        trk.doStep(currentCommunicationPoint=t, communicationStepSize=hs)
        y, tau = arm.getReal(yv), trk.getReal(tau_out)
        arm.setReal(tau_in, to_arm(tau))
        trk.setReal(meas_in, y)
        ts.append((k + 1) * hs)
        ys.append(y)
        taus.append(tau)
    return ts, ys, taus


def throw_outcome(y_release, p, prob) -> tuple[float, float]:
    """(ball speed [m/s], range [m]) of a ball leaving the grip point at arm state y (6,)
    (``study.ocp.throw.release_outcome``: the problem's ball and drag)."""
    from study.ocp.throw import release_outcome

    return release_outcome(y_release, p, prob)


@dataclass(frozen=True)
class LoopFmus:
    """The closed loop's FMU files: ``arm`` (Arm3.fmu, pythonfmu) and ``native_arm``
    (Arm3Native, FMI 2 CS) as built by the fmu stage; ``tracker`` (Arm3Tracker.fmu,
    pythonfmu) and ``native_tracker`` (Arm3TrackerNative, FMI 2 CS), written here."""

    arm: Path
    native_arm: Path
    tracker: Path
    native_tracker: Path


def tracker_parameters(params) -> tuple[dict, dict]:
    """The trackers' parameter values: (Arm3Tracker.fmu: Kp, Kd and the symmetric saturation
    ``runs.tracker_saturation``; Arm3TrackerNative: Kp, Kd and the per-direction bounds
    tau_min_i = -tau_extension_i, tau_max_i = tau_flexion_i) [N m/rad, N m s/rad, N m]."""
    from study.ocp.runs import tracker_saturation

    c, t = params.ocp.closed_loop, params.ocp.throw
    gains = {**{f"Kp{i + 1}": c.Kp[i] for i in range(3)},
             **{f"Kd{i + 1}": c.Kd[i] for i in range(3)}}  # fmt: skip
    sat = tracker_saturation(params)
    python = {**gains, **{f"tau_max{i + 1}": sat[i] for i in range(3)}}
    native = {**gains, **{f"tau_min{i + 1}": -t.tau_extension[i] for i in range(3)},
              **{f"tau_max{i + 1}": t.tau_flexion[i] for i in range(3)}}  # fmt: skip
    return python, native


def build_trackers(params, res, fmus: LoopFmus) -> dict:
    """Build both trackers of throw ``res`` (nodes, feed-forward on its grid of whole ns);
    returns the native tracker's parameter values (the SSD binds them)."""
    from arm3_fmu.native.tracker import build_fmu
    from arm3_tracker.build import build_tracker, reference_json

    hs = step_ns(res.T / res.mesh.intervals) * 1e-9
    python, native = tracker_parameters(params)
    nodes = (res.x[:, :3], res.x[:, 3:], res.u)
    build_tracker(fmus.tracker, reference_json(0.0, hs, *nodes, python), python)
    with tempfile.TemporaryDirectory(prefix="arm3_tracker_ref_") as tmp:
        ref = Path(tmp) / "reference.json"
        ref.write_bytes(reference_json(0.0, hs, *nodes, native))
        build_fmu(ref, 2, fmus.native_tracker)
    return native


def _perturbed_open_loop(arm_fmu, p, y0, res, tol, disturb):
    from arm3_fmu.run import run_fmu
    from arm3_fmu.runtime.variables import start_values

    from study.ocp.transcription import piecewise_torque

    base = piecewise_torque(res)

    def tau(t):
        b = base(t)
        return tuple(b[i] + disturb[i] for i in range(3))

    h = step_ns(res.T / res.mesh.intervals) * 1e-9
    run = run_fmu(
        arm_fmu,
        stop_time=h * res.mesh.intervals,
        output_interval=h,
        start_values=start_values(p, y0, rtol=tol, atol=tol),
        torque=tau,
        outputs=list(STATE_NAMES),
    )
    if run.status != "ok":
        return None
    return np.array([run.values[n][-1] for n in STATE_NAMES])


def _closed_loop(arm_fmu, tracker_fmu, p, y0, res, tol, disturb, tracker_start):
    from arm3_fmu.runtime.variables import start_values

    h = res.T / res.mesh.intervals
    arm_start = start_values(p, y0, rtol=tol, atol=tol)
    # A constant torque disturbance enters on top of the tracker's output (the loop is ours);
    # None keeps the nominal loop free of any added zero.
    run = run_fmpy(
        arm_fmu, tracker_fmu, arm_start, tracker_start, h, res.mesh.intervals,
        disturb=disturb if any(disturb) else None,
    )  # fmt: skip
    return run.y[-1] if run.status == "ok" else None


def unit_direction(rng, n: int) -> np.ndarray:
    """A direction drawn uniformly on the unit sphere of R^n (normalised normal draws)."""
    v = rng.normal(size=n)
    return v / np.linalg.norm(v)


def members(c, p, y0, rng) -> list[tuple]:
    """One seed's sensitivity members (grid, size, body, start state (6,), torque
    disturbance (3,) [N m]), drawn from ``rng`` in a fixed order: per ``body_rel`` rel,
    ``body_samples`` bodies with every field of ``body_fields`` scaled by 1 + rel U(-1, 1);
    per torque amplitude A, six constant disturbances A u / max|u|, u ~ U(-1, 1)^3 (the
    largest joint's is A); per initial delta, ``initial_samples`` starts y0 + delta v, v a
    random unit direction of R^6."""
    out = []
    for rel in c.body_rel:
        for _ in range(c.body_samples):
            scale = 1.0 + rel * rng.uniform(-1.0, 1.0, size=len(c.body_fields))
            q = p.replace(**{f: getattr(p, f) * s for f, s in zip(c.body_fields, scale)})
            out.append(("body", rel, q, y0, (0.0, 0.0, 0.0)))
    for amp in c.torque_amplitudes:
        for _ in range(6):
            u = rng.uniform(-1.0, 1.0, size=3)
            out.append(("torque", amp, p, y0, tuple(float(x) for x in amp * u / np.abs(u).max())))
    for delta in c.initial_deltas:
        for _ in range(c.initial_samples):
            out.append(("initial", delta, p, y0 + delta * unit_direction(rng, 6), (0.0,) * 3))
    return out


def sensitivity(params, res, p, arm_fmu, tracker_fmu, tracker_start) -> pd.DataFrame:
    """Closed-loop vs open-loop throw range over body, torque and initial perturbations,
    ``ocp.closed_loop.seeds`` seeds of ``members`` each, seed s drawing from
    ``default_rng([seed, s])`` (a seed's members do not depend on how many seeds run).

    One row per member: seed, member, grid (body | torque | initial), size (rel [-] |
    amplitude [N m] | delta [rad, rad/s]), range [m] and release speed [m/s] open loop
    (the optimal torques), closed loop (the tracker) and under perfect tracking (the
    reference joint angles and rates prescribed exactly: on a perturbed body the hand
    path still changes with the segment lengths); a failed run leaves NaN.
    """
    c = params.ocp.closed_loop
    tol = params.ocp.replay.fmu_tol
    from study.ocp.runs import throw_problem

    prob = throw_problem(params)
    y0 = np.array(res.x[0], dtype=float)
    rows = []
    for seed in range(c.seeds):
        rng = np.random.default_rng([c.seed, seed])
        for k, (grid, size, q, y, d) in enumerate(members(c, p, y0, rng)):
            row = {"seed": seed, "member": k, "grid": grid, "size": size}
            ends = {
                "open": _perturbed_open_loop(arm_fmu, q, y, res, tol, d),
                "closed": _closed_loop(arm_fmu, tracker_fmu, q, y, res, tol, d, tracker_start),
                "perfect": np.asarray(res.x[-1], dtype=float),
            }
            for loop, end in ends.items():
                speed, rng_m = throw_outcome(end, q, prob) if end is not None else (math.nan,) * 2
                row[f"{loop}_range"] = rng_m
                row[f"{loop}_speed"] = speed
            rows.append(row)
    return pd.DataFrame(rows)


def _master_row(master: str, run: LoopRun, res, p, prob, n: int, offset: float) -> dict:
    """A nominal-table row: the run's release speed and range against the OCP's, its end
    state against the OCP's, and the largest tracker feedback |tau - tau_ff| [N m]."""
    speed0, range0 = res.quantities["release_speed"], res.quantities["range"]
    row = {"master": master, "start_offset": offset, "status": run.status, "message": run.message}
    if run.status == "ok" and len(run.y) == n:
        speed, rng_m = throw_outcome(run.y[-1], p, prob)
        row.update(
            release_speed=speed, range=rng_m, ocp_speed=speed0, ocp_range=range0,
            speed_rel=abs(speed - speed0) / speed0, range_rel=abs(rng_m - range0) / range0,
            end_dtheta=float(np.abs(run.y[-1, :3] - res.x[-1, :3]).max()),
            # tau[k], recorded after step k, is the tracker's output for step k + 1.
            feedback_max=float(np.abs(np.asarray(run.tau)[: n - 1] - res.u[1:]).max()),
        )  # fmt: skip
    return row


def feedback_check(params, res, p, fmus: LoopFmus, native: dict, tmp: Path) -> list[dict]:
    """The loop off its reference, in libcosim as a file: the SSP rewritten (in ``tmp``)
    with the arm's start state offset by ``closed_loop.check_delta`` along a unit direction
    of R^6 drawn from ``default_rng([seed, 2**31])`` (apart from the sensitivity seeds),
    beside the fmpy loop and the open loop (the optimal torques) from the same start."""
    from arm3_fmu.runtime.variables import start_values

    from study.ocp.runs import throw_problem

    c, tol = params.ocp.closed_loop, params.ocp.replay.fmu_tol
    N = res.mesh.intervals
    hs = step_ns(res.T / N) * 1e-9
    y0 = res.x[0] + c.check_delta * unit_direction(np.random.default_rng([c.seed, 2**31]), 6)
    start = start_values(p, y0, rtol=tol, atol=tol)
    ssp = write_ssp(tmp / "offset.ssp", fmus.native_arm, fmus.native_tracker, start, hs * N,
                    hs, native)  # fmt: skip
    prob = throw_problem(params)
    end = _perturbed_open_loop(fmus.native_arm, p, y0, res, tol, (0.0, 0.0, 0.0))
    o_speed, o_range = throw_outcome(end, p, prob) if end is not None else (math.nan,) * 2
    runs = {
        "libcosim": run_libcosim(ssp),
        "fmpy": run_fmpy(fmus.native_arm, fmus.native_tracker, start, {}, hs, N),
    }
    dy = _dy_from_libcosim(runs)
    return [{**_master_row(m, run, res, p, prob, N, c.check_delta), "dy_libcosim": dy[m],
             "open_speed": o_speed, "open_range": o_range} for m, run in runs.items()]  # fmt: skip


def closed_loop_study(params, res, p, fmus: LoopFmus, ssp_out):
    """Build both trackers for throw ``res`` (body ``p``, hanging), write the SSP of the
    native pair, run it in libcosim as a file and in the fmpy loop, the pythonfmu pair in
    the fmpy loop, the feedback check off the reference, and the sensitivity members
    (native pair).

    Returns (nominal DataFrame: one row per master and start offset [rad, rad/s] with
    release speed and range, their relative differences from the OCP, the tracker's largest
    feedback [N m], the largest state difference from the libcosim run of the same start
    ``dy_libcosim`` and, off the reference, the open loop's ``open_speed``/``open_range``;
    sensitivity DataFrame, see ``sensitivity``).
    """
    from arm3_fmu.runtime.variables import start_values

    from study.ocp.runs import throw_problem

    tol = params.ocp.replay.fmu_tol
    N = res.mesh.intervals
    hs = step_ns(res.T / N) * 1e-9
    native = build_trackers(params, res, fmus)
    arm_start = start_values(p, res.x[0], rtol=tol, atol=tol)
    write_ssp(ssp_out, fmus.native_arm, fmus.native_tracker, arm_start, hs * N, hs, native)
    runs = {
        "libcosim": run_libcosim(ssp_out),
        "fmpy": run_fmpy(fmus.native_arm, fmus.native_tracker, arm_start, {}, hs, N),
        "fmpy, pythonfmu": run_fmpy(fmus.arm, fmus.tracker, arm_start, {}, hs, N),
    }
    prob = throw_problem(params)
    dy = _dy_from_libcosim(runs)
    nominal = pd.DataFrame([{**_master_row(m, run, res, p, prob, N, 0.0), "dy_libcosim": dy[m]}
                            for m, run in runs.items()])  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="arm3_check_") as tmp:
        check = pd.DataFrame(feedback_check(params, res, p, fmus, native, Path(tmp)))
    nominal = pd.concat([nominal, check], ignore_index=True)
    sens = sensitivity(params, res, p, fmus.native_arm, fmus.native_tracker, {})
    return nominal, sens


def _dy_from_libcosim(runs: dict) -> dict:
    """Per master, its largest |y - y_libcosim| over every step and state [rad, rad/s]
    (0 for libcosim itself; NaN where a run failed)."""
    a = runs["libcosim"]
    out = {}
    for k, b in runs.items():
        same = a.status == b.status == "ok" and a.y.shape == b.y.shape and len(a.y)
        out[k] = float(np.abs(a.y - b.y).max()) if same else math.nan
    return out


def closed_loop_tables(params, throws: dict, fmus: LoopFmus, ssp_out):
    """``closed_loop_study`` of the throw of ``ocp.closed_loop.body`` (``throws``: body ->
    (OcpResult, ArmParameters)); without a successful throw to track, a one-row table that
    says why (the report reads it) and an empty sensitivity table."""
    body = params.ocp.closed_loop.body
    if body in throws and throws[body][0].status == "ok":
        return closed_loop_study(params, *throws[body], fmus, ssp_out)
    nominal = pd.DataFrame([{"master": "none", "status": "failed",
                             "message": f"no successful throw for body {body!r}"}])  # fmt: skip
    return nominal, pd.DataFrame(columns=["seed", "grid", "size", "open_range", "closed_range"])
