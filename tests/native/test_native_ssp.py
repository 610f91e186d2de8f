"""The SSP system of native FMUs (Arm3Native FMI 2 + Arm3TrackerNative), as the ocp stage
writes data/ssp/throw.ssp: run as a file in libcosim (``ssp_run.py``, a fresh interpreter
importing libcosimpy only) it reproduces an independent DOP853 reference, equals our fmpy
loop, and equals the pythonfmu pair (Arm3.fmu + Arm3Tracker.fmu, a second implementation of
the arm and of the law) off the reference too.
"""

from __future__ import annotations

import zipfile

import arm3
import numpy as np
import pytest

# The installed pythonfmu before any FMU is instantiated in this worker (see arm3_tracker.build).
import pythonfmu.builder  # noqa: F401

from study.ocp import transcription as O
from study.ocp.cosim import run_fmpy, run_libcosim, step_ns, write_ssp
from tests.native.conftest import need_cc

pytestmark = pytest.mark.slow
N, H = 12, 0.01  # control intervals, communication step [s]
GAINS = {"Kp1": 30.0, "Kp2": 15.0, "Kp3": 1.0, "Kd1": 1.5, "Kd2": 0.8, "Kd3": 0.05}
NATIVE = GAINS | {"tau_min1": -5.0, "tau_max1": 5.0, "tau_min2": -5.0, "tau_max2": 5.0,
                  "tau_min3": -5.0, "tau_max3": 5.0}  # fmt: skip
PYTHON = GAINS | {"tau_max1": 5.0, "tau_max2": 5.0, "tau_max3": 5.0}


@pytest.fixture(scope="module")
def system(tmp_path_factory, native_fmu2, pythonfmu_fmu):
    from arm3_fmu.native.tracker import build_fmu
    from arm3_fmu.runtime.variables import start_values
    from arm3_tracker.build import build_tracker, reference_json

    need_cc()
    d = tmp_path_factory.mktemp("native_ssp")
    p = arm3.ArmParameters(convention="hanging", c2=0.05)
    t = np.arange(N) * H
    tau = np.column_stack([0.8 * np.cos(7 * t), -0.4 + 0.2 * t, 0.05 * np.sin(11 * t)])
    x0 = np.array([0.3, -0.2, 0.1, 0.0, 0.5, 0.0])
    res = O.OcpResult("ref", "hanging", "paper", O.Mesh(N, 1), np.arange(N + 1) * H,
                      np.tile(x0, (N + 1, 1)), tau, N * H, 0.0, "ok", "", 0, 0.0, 0.0)  # fmt: skip
    res.x = O.reintegrate(res, p, tol=1e-12)  # independent reference nodes (DOP853)
    h = step_ns(H) * 1e-9
    nodes = (res.x[:, :3], res.x[:, 3:], res.u)
    (d / "ref.json").write_bytes(reference_json(0.0, h, *nodes, NATIVE))
    tracker = build_fmu(d / "ref.json", 2, d / "Arm3TrackerNative.fmu")
    py_tracker = build_tracker(d / "Arm3Tracker.fmu", reference_json(0.0, h, *nodes, PYTHON),
                               PYTHON)  # fmt: skip
    start = start_values(p, res.x[0], rtol=1e-12, atol=1e-12)
    ssp = write_ssp(d / "throw.ssp", native_fmu2, tracker, start, N * h, h, NATIVE)
    return p, res, native_fmu2, tracker, pythonfmu_fmu, py_tracker, ssp, start


def test_the_ssp_holds_the_native_fmus_and_the_bounds(system):
    *_, ssp, start = system
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
        blobs = {n: z.read(n) for n in names if n.endswith(".fmu")}
    assert names == {"SystemStructure.ssd", "resources/Arm3Native_fmi2.fmu",
                     "resources/Arm3TrackerNative.fmu"}  # fmt: skip
    for blob in blobs.values():  # C binaries, no Python slave inside
        import io

        inner = zipfile.ZipFile(io.BytesIO(blob)).namelist()
        assert any(n.startswith("binaries/linux64/") and n.endswith(".so") for n in inner)
        assert not any(n.endswith(".py") for n in inner)
    for name, value in NATIVE.items():
        assert f'<ssv:Parameter name="{name}"><ssv:Real value="{value!r}"/>' in ssd
    for name in arm3.STATE_NAMES:
        assert f'<ssv:Parameter name="{name}_0"><ssv:Real value="{start[name]!r}"/>' in ssd
    assert ssd.count("<ssc:Real unit=") == ssd.count("<ssd:Connector ") == 18


def test_native_ssp_as_a_file_reproduces_the_reference(system):
    p, res, arm, tracker, py_arm, py_tracker, ssp, start = system
    a = run_libcosim(ssp)
    b = run_fmpy(arm, tracker, start, {}, H, N)
    c = run_fmpy(py_arm, py_tracker, start, {}, H, N)
    assert a.status == b.status == c.status == "ok", (a.message, b.message, c.message)
    assert np.abs(a.y - res.x[1:]).max() < 1e-8  # hanging, c2 from the SSD's bindings
    assert np.abs(a.y - b.y).max() < 1e-12
    assert np.abs(a.y - c.y).max() < 1e-9  # C and Python, the same DOP853 step-ahead
    assert np.abs(a.tau[:-1] - res.u[1:]).max() < 1e-6


def test_native_and_python_trackers_agree_off_the_reference(system, tmp_path):
    from arm3_fmu.runtime.variables import start_values

    p, res, arm, tracker, py_arm, py_tracker, _, _ = system
    y0 = res.x[0] + np.array([0.02, -0.01, 0.03, 0.1, 0.0, -0.1])
    pert = start_values(p, y0, rtol=1e-12, atol=1e-12)
    h = step_ns(H) * 1e-9
    a = run_libcosim(write_ssp(tmp_path / "pert.ssp", arm, tracker, pert, N * h, h, NATIVE))
    c = run_fmpy(py_arm, py_tracker, pert, {}, H, N)
    assert a.status == c.status == "ok"
    # The feedback acts (the start is off the reference) and both laws give the same torques.
    assert np.abs(a.tau[0] - res.u[1]).max() > 0.1
    assert np.abs(a.tau - c.tau).max() < 1e-8 and np.abs(a.y - c.y).max() < 1e-9
