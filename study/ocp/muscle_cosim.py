"""The muscle-driven throw as an SSP system any SSP tool can run: data/ssp/throw_muscles.ssp.

Three native FMI 2 co-simulation FMUs (no host Python):

- ``arm``: Arm3Native with the ball folded into the hand (``study.ocp.ball.carrying``: its
  body parameters bound in the SSD), its start state through the initial-state parameters
  ``theta1_0`` ... ``omega3_0``;
- ``muscles``: ArmMuscles of the throw's muscle set (``python -m arm3_fmu.native.muscles``),
  every activation starting at its a_min, as the OCP's start;
- ``controller``: ArmMusclesController (``python -m arm3_fmu.native.tracker --muscles``)
  whose reference is the OCP's dense solution on the communication grid (theta, omega at
  every communication point, the excitations as feed-forward) and whose gains Kp, Kd are
  SSD parameters.

Connections: arm theta/omega -> muscles and controller; controller e_<m> -> muscles;
muscles tau1..3 -> arm. Units on every connector (rad, rad/s, N.m, 1), declared in
``ssd:Units``; the step in the DefaultExperiment's OSP annotation. The communication step
is h / ceil(h / ``ocp.muscles.ssp.step``) (h the OCP's control interval), in whole ns.

``cosim.run_ssp_file`` runs the archive as a file: ``study/ocp/ssp_run.py`` (libcosimpy only) in a
fresh interpreter.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from arm3.names import INPUT_NAMES, STATE_NAMES

from study.ocp.cosim import (
    OSP_NS,
    SSC_NS,
    SSD_NS,
    SSV_NS,
    UNITS,
    connections_xml,
    experiment_xml,
    run_ssp_file,
    step_ns,
    units_xml,
    write_archive,
)

ARM, MUSCLES, CONTROLLER = "arm", "muscles", "controller"
SSP_UNITS = {**UNITS, "1": {}}


def _unit(name: str) -> str:
    stem = name.rstrip("0123456789")
    return {"theta": "rad", "omega": "rad/s", "tau": "N.m"}.get(stem, "1")


def _connectors(inputs, outputs) -> str:
    return "".join(
        f'<ssd:Connector name={quoteattr(n)} kind="{kind}"><ssc:Real unit="{_unit(n)}"/>'
        "</ssd:Connector>"
        for kind, names in (("input", inputs), ("output", outputs))
        for n in names
    )


def _bindings(values: dict) -> str:
    rows = []
    for k, v in values.items():
        if isinstance(v, bool):
            val = f'<ssv:Boolean value="{"true" if v else "false"}"/>'
        else:
            val = f'<ssv:Real value="{float(v)!r}"/>'
        rows.append(f"<ssv:Parameter name={quoteattr(k)}>{val}</ssv:Parameter>")
    return (
        "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
        f'<ssv:ParameterSet version="1.0" name="start"><ssv:Parameters>{"".join(rows)}'
        "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
        "</ssd:ParameterBindings>"
    )


def ssd_xml(names, arm_start: dict, muscles_start: dict, gains: dict, stop_time: float,
            step: float) -> str:  # fmt: skip
    """SystemStructure.ssd of the three components (see the module docstring); ``names``:
    the muscle names; the start dicts are bound as inline parameter sets."""
    exc = [f"e_{m}" for m in names]
    comps = (
        (ARM, "Arm3Native.fmu", INPUT_NAMES, STATE_NAMES, arm_start),
        (MUSCLES, "ArmMuscles.fmu", (*STATE_NAMES, *exc), INPUT_NAMES, muscles_start),
        (CONTROLLER, "ArmMusclesController.fmu", STATE_NAMES, exc, gains),
    )
    elements = "".join(
        f'<ssd:Component name="{c}" source="resources/{src}" '
        f'type="application/x-fmu-sharedlibrary"><ssd:Connectors>{_connectors(i, o)}'
        f"</ssd:Connectors>{_bindings(start)}</ssd:Component>"
        for c, src, i, o, start in comps
    )
    conns = [(ARM, n, MUSCLES, n) for n in STATE_NAMES]
    conns += [(ARM, n, CONTROLLER, n) for n in STATE_NAMES]
    conns += [(CONTROLLER, n, MUSCLES, n) for n in exc]
    conns += [(MUSCLES, n, ARM, n) for n in INPUT_NAMES]
    conn_xml = connections_xml(conns)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<ssd:SystemStructureDescription xmlns:ssd="{SSD_NS}" xmlns:ssc="{SSC_NS}" '
        f'xmlns:ssv="{SSV_NS}" xmlns:osp="{OSP_NS}" version="1.0" name="throw_muscles">'
        f'<ssd:System name="throw_muscles"><ssd:Elements>{elements}</ssd:Elements>'
        f"<ssd:Connections>{conn_xml}</ssd:Connections></ssd:System>"
        f"{units_xml(SSP_UNITS)}{experiment_xml(stop_time, step)}"
        "</ssd:SystemStructureDescription>\n"
    )


def comm_grid(T: float, intervals: int, step: float) -> tuple[int, float]:
    """(communication steps per control interval, the step [s] in whole ns)."""
    h = T / intervals
    pieces = max(1, math.ceil(h / step - 1e-9))
    return pieces, step_ns(h / pieces) * 1e-9


def reference(res, d, pieces: int, hc: float, gains: dict) -> dict:
    """The controller's reference: the dense solution ``d`` (sampled ``pieces`` per control
    interval) at every communication point, the excitations held per communication step."""
    th, om = d.x[:, :3], d.x[:, 3:6]
    e_ff = np.repeat(np.asarray(res.u, dtype=float), pieces, axis=0)
    return {"t0": 0.0, "h": hc, "theta": th.tolist(), "omega": om.tolist(),
            "e_ff": e_ff.tolist(), "parameters": gains, "convention": res.convention}  # fmt: skip


def build(params, res, d, loaded, prob, arm_fmu, out_dir: Path) -> tuple[Path, dict]:
    """Build ArmMuscles and ArmMusclesController (FMI 2) into ``out_dir`` (beside their
    reference.json) and compose the SSD. Returns (archive name under resources/ -> FMU
    path, {"ssd": the SSD text, "step": communication step [s], "steps": their number}).
    ``d``: the dense solution sampled on the communication grid."""
    from arm3_fmu.native import muscles as NM
    from arm3_fmu.native import tracker as NT
    from arm3_fmu.runtime.variables import start_values

    s = params.ocp.muscles.ssp
    N = res.mesh.intervals
    pieces, hc = comm_grid(res.T, N, s.step)
    if d.t.size != N * pieces + 1:
        raise ValueError(f"dense grid {d.t.size} != communication grid {N * pieces + 1}")
    gains = {**{f"Kp{i + 1}": s.Kp[i] for i in range(3)},
             **{f"Kd{i + 1}": s.Kd[i] for i in range(3)}}  # fmt: skip
    ref = out_dir / "reference.json"
    ref.write_text(json.dumps(reference(res, d, pieces, hc, gains), sort_keys=True))
    ms = prob.muscles
    mus = NM.build_fmu(ms, 2, out_dir / "ArmMuscles.fmu")
    ctl = NT.build_fmu(ref, 2, out_dir / "ArmMusclesController.fmu", muscles=ms)
    arm_start = start_values(loaded, res.x[0][:6], rtol=s.fmu_tol, atol=s.fmu_tol)
    arm_start = {(f"{k}_0" if k in STATE_NAMES else k): v for k, v in arm_start.items()}
    mus_start = {"hanging": True, "rtol": s.fmu_tol, "atol": s.fmu_tol}
    ssd = ssd_xml(ms.names, arm_start, mus_start, gains, hc * N * pieces, hc)
    fmus = {"Arm3Native.fmu": arm_fmu, "ArmMuscles.fmu": mus,
            "ArmMusclesController.fmu": ctl}  # fmt: skip
    return fmus, {"ssd": ssd, "step": hc, "steps": N * pieces}


def ssp_row(out: dict, res, loaded, prob, steps: int) -> dict:
    """The ``ocp_muscles_ssp.parquet`` row: the arm's state after the last step, flown as the
    OCP's release; relative differences from the OCP's release speed and range."""
    from study.ocp.muscle_throw import release_outcome

    row = {"master": "libcosim", "status": out["status"], "message": out["message"]}
    v = out["values"]
    key = f"{ARM}.{STATE_NAMES[0]}"
    if out["status"] != "ok" or len(v.get(key, [])) != steps:
        if out["status"] == "ok":
            row.update(status="error", message=f"{len(v.get(key, []))} of {steps} steps")
        return row
    y = np.array([v[f"{ARM}.{n}"][-1] for n in STATE_NAMES])
    speed, rng = release_outcome(y, loaded, prob)
    s0, r0 = res.quantities["release_speed"], res.quantities["range"]
    e_cols = [k for k in v if k.startswith(f"{CONTROLLER}.e_")]
    return {**row, "step": out["step"], "steps": steps, "release_speed": speed, "range": rng,
            "ocp_speed": s0, "ocp_range": r0, "speed_rel": abs(speed - s0) / s0,
            "range_rel": abs(rng - r0) / abs(r0),
            "end_dtheta": float(np.abs(y[:3] - res.x[-1, :3]).max()),
            "excitation_max": float(max(max(v[k]) for k in e_cols))}  # fmt: skip


def ssp_study(params, res, d, loaded, prob, arm_fmu, ssp_out) -> dict:
    """Build the system, write ``ssp_out``, run it as a file; the row (``ssp_row``)."""
    with tempfile.TemporaryDirectory(prefix="arm3_mssp_") as tmp:
        fmus, meta = build(params, res, d, loaded, prob, arm_fmu, Path(tmp))
        write_archive(ssp_out, meta["ssd"], fmus)
    return ssp_row(run_ssp_file(ssp_out), res, loaded, prob, meta["steps"])
