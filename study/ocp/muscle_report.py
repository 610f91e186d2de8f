"""The muscle-driven throw's subsection of the ocp report (template
``templates/muscle_throw.md``) and its figure: every sentence from the ``ocp_muscles``
tables, the torque-driven throw of the same body as the comparison row."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from study.ocp.dense import DENSE_INTEGRATOR
from study.report.template import render

TEMPLATE = Path(__file__).with_name("templates") / "muscle_throw.md"
TENDON_TEXT = {
    "rigid": "Every tendon is rigid: the file's compliant tendons (explicit formulation) are "
    "too stiff for explicit RK substeps (docs/ocp.md, measured).",
    "as_set": "The tendons are as the muscle set gives them (explicit compliant formulation).",
}
JOINTS = ("shoulder", "elbow", "wrist")


def _row(r, drive: str) -> str:
    rates = " / ".join(f"{math.degrees(r[f'peak_rate{i}']):,.0f}" for i in (1, 2, 3))
    taus = " / ".join(f"{r[f'peak_tau{i}']:.1f}" for i in (1, 2, 3))
    pows = " / ".join(f"{r[f'peak_power{i}']:,.0f}" for i in (1, 2, 3))
    return (
        f"| {r.body} | {drive} | {r.status} | {r.release_T:.3f} | {r.release_speed:.2f} | "
        f"{math.degrees(r.release_angle):.1f} | {r.range:.2f} | {rates} | {taus} | {pows} |"
    )


def comparison_sentence(m, t) -> str:
    """Muscle-driven against torque-driven: ball speed, range, peak rates (same body)."""
    if t is None:
        return f"No torque-driven throw of the {m.body} body to compare with."
    ratio = m.release_speed / t.release_speed
    faster = [n for i, n in enumerate(JOINTS, 1) if m[f"peak_rate{i}"] > t[f"peak_rate{i}"]]
    return (
        f"Driven by its muscles the {m.body} arm releases the ball at {m.release_speed:.1f} m/s, "
        f"{ratio:.0%} of the torque-driven {t.release_speed:.1f} m/s, and throws it "
        f"{m.range:.1f} m against {t.range:.1f} m; the peak joint rates are "
        + " / ".join(f"{math.degrees(m[f'peak_rate{i}']):,.0f}" for i in (1, 2, 3))
        + " deg/s (shoulder / elbow / wrist) against "
        + " / ".join(f"{math.degrees(t[f'peak_rate{i}']):,.0f}" for i in (1, 2, 3))
        + (f"; higher at the {', '.join(faster)}." if faster else ", lower at every joint.")
    )


def limits_sentence(m, params) -> str:
    """Release time at a bound, the strongest muscle force, the activations at 1."""
    t = params.ocp.throw
    force = {c[len("peak_force_") :]: m[c] for c in m.index if c.startswith("peak_force_")}
    name = max(force, key=force.get)
    s = (
        f"The largest musculotendon force is {name}'s {force[name]:,.0f} N; every muscle's "
        "force follows from its activation, force-length and force-velocity curves, so no "
        "torque bound is imposed (the peak torques above are what the muscles produce)"
    )
    if m.release_T >= t.release[1] - 1e-3:
        s += (
            f". The release time sits at the upper end of its interval ({t.release[1]:g} s): "
            "the optimum is at that bound, so a longer allowed time may throw further"
        )
    return s + "."


def dense_sentence(m, params) -> str:
    """Joint limits and activation bounds on the dense solution, before and after the
    dense-driven re-solves."""
    rp = params.ocp.replay
    before = max(m[f"angle_violation{i}_first"] for i in (1, 2, 3))
    after = max(m[f"angle_violation{i}"] for i in (1, 2, 3))
    ok = after <= rp.angle_tol and m.activation_violation <= rp.bound_tol
    reint = (
        f" One continuous DOP853 run from the start under the optimal excitations (the "
        f"transcription's own integration error, {m.substeps_max} RK4 substeps per interval) "
        f"ends {m.reint_dtheta:.2g} rad from the OCP's release state and releases the ball at "
        f"{m.reint_speed:.3f} m/s against {m.release_speed:.3f} m/s "
        f"({abs(m.reint_speed - m.release_speed) / m.release_speed:.1e} relative)."
    )
    return (
        f"On the {DENSE_INTEGRATOR} dense solution (<= {1e3 * rp.dense_spacing:g} ms) the "
        f"largest joint-limit excess is {math.degrees(before):.3f} deg before and "
        f"{math.degrees(after):.3f} deg after {int(m.dense_resolves)} dense-driven re-solve(s), "
        f"and the activations leave [a_min, 1] by at most {m.activation_violation:.1e}: "
        f"{'within' if ok else 'NOT within'} the {math.degrees(rp.angle_tol):.2g} deg and "
        f"{100 * rp.bound_tol:g} % tolerances." + reint
    )


def multistart_sentence(ms: pd.DataFrame, params) -> str:
    """Best found from N starts, how often, the distinct optima."""
    from study.ocp.multistart import summarize

    c = params.ocp.muscles.multistart
    s = summarize(ms, within=c.within, distinct=c.distinct)
    opt = "; ".join(f"{o.range:.2f} m at {o.release_speed:.2f} m/s ({o.starts})" for o in s.optima)
    return (
        f"This is the best found from {s.starts} start{'s' if s.starts != 1 else ''} (seed "
        f"{c.seed}; {s.converged} converged; {100 * s.share_within:.0f} % within "
        f"{100 * c.within:g} % of the best objective; distinct optima: {opt or 'none'}), not "
        "proven optimal; the full profile is `dvc exp run -S ocp.muscles.multistart.starts=50`."
    )


def ssp_sentence(ssp: pd.DataFrame | None, params) -> str:
    """data/ssp/throw_muscles.ssp run as a file in libcosim against the OCP."""
    if ssp is None or not len(ssp):
        return "The muscle SSP was not run."
    r = ssp.iloc[0]
    if r.status != "ok":
        return f"data/ssp/throw_muscles.ssp did not run: {r.status}: {r.message}."
    tol = params.ocp.muscles.ssp.match_tol
    return (
        "data/ssp/throw_muscles.ssp (Arm3Native with the ball + ArmMuscles + "
        "ArmMusclesController, all native FMI 2, step "
        f"{1e3 * r.step:.3g} ms in its DefaultExperiment, gains as SSD parameters) run as a "
        f"file in libcosim releases the ball at {r.release_speed:.3f} m/s against the OCP's "
        f"{r.ocp_speed:.3f} m/s (relative difference {r.speed_rel:.1e}, "
        f"{'within' if r.speed_rel <= tol else 'outside'} {tol:.0%}); range {r.range:.2f} m "
        f"against {r.ocp_range:.2f} m."
    )


def muscle_block(params, table, ms, ssp, torque_throws) -> str | None:
    """The subsection, or None without a muscle-driven row."""
    if table is None or not len(table):
        return None
    m = table.iloc[0]
    c = params.ocp.muscles
    vals = {
        "n_muscles": str(int(m.get("muscles", 0) or 0)),
        "muscle_set": c.muscle_set,
        "intervals": str(c.intervals),
        "substeps": str(c.substeps),
        "tendon": TENDON_TEXT[c.tendon],
        "body": c.body,
        "hessian": "a limited-memory" if c.hessian == "limited-memory" else "the exact",
    }
    if m.status != "ok":
        vals.update(
            rows=f"| {m.body} | muscles | {m.status}: {m.message} | | | | | | | |",
            comparison=None,
            limits=None,
            dense=None,
            ssp=None,
            multistart=multistart_sentence(ms, params),
        )
        return render(TEMPLATE, vals).rstrip("\n")
    t = torque_throws[(torque_throws.problem == "throw") & (torque_throws.body == m.body)]
    t = t.iloc[0] if len(t) else None
    rows = [_row(m, "muscles")] + ([_row(t, "torques")] if t is not None else [])
    vals.update(
        rows="\n".join(rows),
        comparison=comparison_sentence(m, t),
        limits=limits_sentence(m, params),
        dense=dense_sentence(m, params),
        multistart=multistart_sentence(ms, params),
        ssp=ssp_sentence(ssp, params),
    )
    return render(TEMPLATE, vals).rstrip("\n")


def muscle_figure(traj: pd.DataFrame | None, out: Path, *, dpi: int) -> list[str]:
    """One PNG of the dense muscle-driven throw: joint angles, the muscles' joint torques,
    every excitation (steps) and activation. Returns its file name (none without data)."""
    from study.report.plots import pyplot

    if traj is None or not len(traj):
        return []
    plt = pyplot()
    fig, ax = plt.subplots(1, 4, figsize=(16, 3.6))
    t = traj.t.to_numpy()
    names = [c[2:] for c in traj.columns if c.startswith("a_")]
    for i in (1, 2, 3):
        ax[0].plot(t, traj[f"theta{i}"], label=f"theta{i}")
        ax[1].plot(t, traj[f"tau{i}"], label=f"tau{i}")
    colors = plt.cm.tab20(np.linspace(0, 1, len(names)))
    for n, col in zip(names, colors):
        ax[2].step(t, traj[f"e_{n}"], where="post", color=col, lw=0.8, label=n)
        ax[3].plot(t, traj[f"a_{n}"], color=col, lw=0.8, label=n)
    ax[0].set(xlabel="t [s]", ylabel="angle [rad]")
    ax[1].set(xlabel="t [s]", ylabel="muscle joint torque [N m]")
    ax[2].set(xlabel="t [s]", ylabel="excitation [-]", ylim=(-0.02, 1.02))
    ax[3].set(xlabel="t [s]", ylabel="activation [-]", ylim=(-0.02, 1.02))
    for a in ax[:2]:
        a.legend(fontsize=7)
    ax[3].legend(fontsize=5, ncol=2, loc="upper left")
    r = traj.iloc[0]
    fig.suptitle(f"muscle throw ({r.body}, {r.convention}): dense solution")
    fig.tight_layout()
    name = f"ocp_muscle_throw_{r.body}_{r.convention}.png"
    fig.savefig(out / name, dpi=dpi)
    plt.close(fig)
    return [name]
