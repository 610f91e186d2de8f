"""The optimal-movement section of REPORT.md: throws, reaches (beside the unforced Table II
problems), the replay as the mesh refines, the closed loop. The skeleton is ``report.md``
beside this module and each subsection a template of ``templates/``; every finding sentence
and number is computed here from the stage's tables."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from study.bvp.tables import OMEGA0, cluster
from study.ocp.cosim import tracker_parameters
from study.ocp.dense import DENSE_INTEGRATOR
from study.ocp.runs import tracker_saturation
from study.ocp.transcription import DEFECT_INTEGRATOR, REINTEGRATION, SCHEME_NAMES
from study.report.markdown import fmt, images, sci
from study.report.template import render

TEMPLATE = Path(__file__).with_name("report.md")
THROW_TEMPLATE = Path(__file__).with_name("templates") / "throw.md"
REACH_TEMPLATE = THROW_TEMPLATE.with_name("reach.md")
UNFORCED_TEMPLATE = THROW_TEMPLATE.with_name("unforced.md")
REFINEMENT_TEMPLATE = THROW_TEMPLATE.with_name("refinement.md")
CLOSED_LOOP_TEMPLATE = THROW_TEMPLATE.with_name("closed_loop.md")


def _f(x, spec=".3g") -> str:
    return fmt(x, spec, missing="NaN")


def _substeps(r) -> str:
    lo, hi = int(r.substeps_min), int(r.substeps_max)
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def _bounds_text(t) -> str:
    """Each joint's flexion and extension bound with its own source."""
    names = ("shoulder", "elbow", "wrist")
    rows = zip(names, t.tau_flexion, t.tau_extension, t.flexion_sources, t.extension_sources)
    return "; ".join(f"{n} flexion {f:g} N m ({fs}), extension {e:g} N m ({es})"
                     for n, f, e, fs, es in rows)  # fmt: skip


def throw_rows(throws: pd.DataFrame) -> list[str]:
    """One table row per throw (main and vacuum rows)."""
    rows = []
    for _, r in throws.iterrows():
        rows.append(
            f"| {r.body} | {r.problem} | {r.status} | {r.iterations_total} | {_f(r.release_T)} | "
            f"{_f(r.release_speed)} | {_f(math.degrees(r.release_angle), '.1f')} | "
            f"{_f(r.release_height)} | {_f(r.range)} | {_f(r.range_vacuum)} | "
            f"{_f(r.replay_dtheta, '.2e')} |"
        )
    return rows


def best_sentence(throws: pd.DataFrame, ms: pd.DataFrame | None) -> str:
    """The longest main throw, called the best found from its number of starts."""
    main = throws[throws.problem == "throw"]
    best = main.loc[main.range.idxmax()]
    n = int((ms.body == best.body).sum()) if ms is not None and len(ms) else 1
    return (
        f"The longest throw is the {best.body} body's, the best found from {n} "
        f"start{'s' if n != 1 else ''} (not proven optimal): released at T = "
        f"{best.release_T:.3f} s at {best.release_speed:.1f} m/s, "
        f"{math.degrees(best.release_angle):.1f} deg above the horizontal, "
        f"{best.release_height:.2f} m above the ground, the ball lands {best.range:.1f} m away."
    )


def drag_sentence(throws: pd.DataFrame) -> str | None:
    """What drag costs: each body's drag range against the same release in vacuum and
    against the throw optimised in vacuum."""
    out = []
    for body, df in throws.groupby("body", sort=False):
        m = df[df.problem == "throw"]
        v = df[df.problem == "throw vacuum"]
        if not len(m):
            continue
        r = m.iloc[0]
        s = (f"{body}: drag shortens the throw from {r.range_vacuum:.1f} m (the same release "
             f"in vacuum) to {r.range:.1f} m")  # fmt: skip
        if len(v):
            s += (f"; optimised in vacuum the throw reaches {v.iloc[0].range:.1f} m at "
                  f"{v.iloc[0].release_speed:.1f} m/s")  # fmt: skip
        out.append(s)
    return ("Drag matters at these speeds (" + "; ".join(out) + ").") if out else None


def active_sentence(throws: pd.DataFrame, traj: pd.DataFrame | None, params) -> str | None:
    """Which limits are active in each main throw: torque bounds (share of the horizon at a
    bound), joint ranges (reached within 1e-3 rad on the dense solution), the release
    interval's end."""
    if traj is None:
        return None
    t = params.ocp.throw
    out = []
    for _, r in throws[throws.problem == "throw"].iterrows():
        d = traj[(traj.problem == r.problem) & (traj.body == r.body)]
        tau = d[["tau1", "tau2", "tau3"]].to_numpy()
        lo, hi = -np.array(t.tau_extension), np.array(t.tau_flexion)
        at = np.mean((np.abs(tau - lo) < 1e-3 * hi) | (np.abs(tau - hi) < 1e-3 * hi), axis=0)
        th = d[["theta1", "theta2", "theta3"]].to_numpy()
        ang = np.column_stack([th[:, 0], th[:, 1] - th[:, 0], th[:, 2] - th[:, 1]])
        names = ("shoulder", "elbow", "wrist")
        touched = []
        for i, (n, (a, b)) in enumerate(zip(names, t_ranges(t))):
            low, high = abs(ang[:, i].min() - a) < 1e-3, abs(ang[:, i].max() - b) < 1e-3
            touched += [f"{n} {w}" for w, hit in (("lower", low), ("upper", high)) if hit]
        tb = ", ".join(f"{n} {100 * a:.0f} %" for n, a in zip(names, at))
        s = (f"{r.body}: the torques sit at a bound for {tb} of the movement; joint limits "
             f"reached: {', '.join(touched) if touched else 'none'}")  # fmt: skip
        if r.release_T >= t.release[1] - 1e-3:
            s += f"; the release time is at its upper bound {t.release[1]:g} s"
        out.append(s)
    return ("The torque bounds are not the only active limits (" + "; ".join(out) + ")."
            if out else None)  # fmt: skip


def t_ranges(t):
    """(shoulder, elbow, wrist) ranges [rad] of ``ocp.throw``."""
    return (t.shoulder, t.elbow, t.wrist)


TABLE_NAMES = {
    "winter": "Winter 2009, Table 4.1 and Figure 4.1",
    "de_leva_male": "de Leva 1996, Table 4, males; hand from the wrist to the middle fingertip",
    "de_leva_female": "de Leva 1996, Table 4, females; hand from the wrist to the middle fingertip",
}


def bodies_sentence(params) -> str:
    """The two bodies with the adult's height, mass and segment table."""
    a = params.ocp.adult
    b, p = a.body(), params.body
    return (
        f"paper, the paper's arm (L = {p.L1:g}, {p.L2:g}, {p.L3:g} m; m = {p.m1:g}, {p.m2:g}, "
        f"{p.m3:g} kg; the paper's source: {params.ocp.paper_body_source}); adult, a person of "
        f"height {a.height:g} m and body mass {a.mass:g} kg "
        f"from {TABLE_NAMES[a.table]} (L = {b.L1:.3f}, {b.L2:.3f}, {b.L3:.3f} m; m = "
        f"{b.m1:.3f}, {b.m2:.3f}, {b.m3:.3f} kg), each without the ball"
    )


def throw_block(params, throws, ms=None, release=None, traj=None, muscle=None) -> str | None:
    """The throw subsection: one row per throw, the best found, drag, active limits, the
    multistart, the dense checks and peaks, release timing; None without throws.
    ``muscle``: the ocp_muscles row(s), a column of the plausibility table."""
    if not len(throws) or not (throws.problem == "throw").any():
        return None
    t = params.ocp.throw
    b = t.ball
    return render(THROW_TEMPLATE, {
        "ball_mass": f"{b.mass:g}", "grip": f"{b.grip:g}", "cd": f"{b.drag_coefficient:g}",
        "diameter": f"{b.diameter:g}", "rho": f"{b.air_density:g}",
        "release_lo": f"{t.release[0]:g}", "release_hi": f"{t.release[1]:g}",
        "shoulder_height": f"{t.shoulder_height:g}", "bounds": _bounds_text(t),
        "rows": "\n".join(throw_rows(throws)),
        "bodies": bodies_sentence(params),
        "best": best_sentence(throws, ms),
        "drag": drag_sentence(throws),
        "active": active_sentence(throws, traj, params),
        "multistart": multistart_block(params, ms, throws),
        "dense": dense_block(params, throws),
        "timing": timing_block(release),
        "plausibility": plausibility_block(params, throws, muscle),
    }).rstrip("\n")  # fmt: skip


def multistart_block(params, ms: pd.DataFrame | None, throws: pd.DataFrame) -> str:
    """Per body: starts, converged, the best found (its range on the refined mesh, the
    throws table's), the share within, the distinct optima of the first solves."""
    from study.ocp.multistart import summarize

    m = params.ocp.throw.multistart
    if ms is None or not len(ms):
        return "No multistart was run."
    main = throws[throws.problem == "throw"].set_index("body")
    out = ["| body | starts | converged | best found: range [m] (refined mesh) | starts within "
           f"{100 * m.within:g} % of the best objective | distinct optima of the first solves: "
           "range [m] (ball speed [m/s], starts) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for body, df in ms.groupby("body", sort=False):
        s = summarize(df, within=m.within, distinct=m.distinct)
        opt = "; ".join(f"{o.range:.2f} ({o.release_speed:.2f}, {o.starts})" for o in s.optima)
        best = _f(main.range.get(body), ".1f") if body in main.index else "NaN"
        out.append(f"| {body} | {s.starts} | {s.converged} | {best} | "
                   f"{100 * s.share_within:.0f} % | {opt} |")  # fmt: skip
    out += ["", (
        f"Starts: seed {m.seed}, start 0 at rest with zero torque, the others random (end "
        "posture, release time, constant torques within the bounds; "
        "study.ocp.throw.throw_start). Each start is solved once on the first mesh (RK4, "
        f"{params.ocp.throw.substeps} substeps per interval), which gives the optima's "
        "ranges; the best is then refined (the refinement subsection), and its range on the "
        "refined mesh is the throw above. Each throw is the best found from that many "
        "starts; more starts may find a longer one (the full profile: "
        "`dvc exp run -S ocp.throw.multistart.starts=50 -S ocp.throw.vacuum_row=true`)."
    )]  # fmt: skip
    return "\n".join(out)


def dense_block(params, throws: pd.DataFrame) -> str:
    """Dense violations (deg, % of the bound) and dense against node peaks."""
    rp = params.ocp.replay
    out = [f"Every path constraint re-checked on the {DENSE_INTEGRATOR} dense solution at "
           f"<= {1e3 * rp.dense_spacing:g} ms spacing (each interval from its node):", "",
           "| body | problem | joint-limit excess shoulder / elbow / wrist [deg] | torque-bound "
           "excess [% of bound] | within tolerance | peak rate shoulder / elbow / wrist "
           "[deg/s] (at nodes) | peak torque [N m] | peak power [W] (at nodes) |",
           "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    n_ok = 0
    for _, r in throws.iterrows():
        ang = [r[f"angle_violation{i}"] for i in (1, 2, 3)]
        tq = [r[f"torque_violation{i}"] for i in (1, 2, 3)]
        ok = max(ang) <= rp.angle_tol and max(tq) <= rp.bound_tol
        n_ok += ok
        deg = [(math.degrees(r[f"peak_rate{i}"]), math.degrees(r[f"peak_rate{i}_nodes"]))
               for i in (1, 2, 3)]  # fmt: skip
        rates = " / ".join(f"{a:,.0f} ({b:,.0f})" for a, b in deg)
        pows = " / ".join(f"{r[f'peak_power{i}']:,.0f} ({r[f'peak_power{i}_nodes']:,.0f})"
                          for i in (1, 2, 3))  # fmt: skip
        out.append(
            f"| {r.body} | {r.problem} | " + " / ".join(f"{math.degrees(a):.3f}" for a in ang)
            + " | " + " / ".join(f"{100 * v:.1e}" for v in tq) + f" | {'yes' if ok else 'NO'} | "
            f"{rates} | " + " / ".join(f"{r[f'peak_tau{i}']:.1f}" for i in (1, 2, 3))
            + f" | {pows} |"
        )  # fmt: skip
    out += ["", (
        f"{n_ok} of {len(throws)} throws meet the tolerances ({math.degrees(rp.angle_tol):.2g} "
        f"deg, {100 * rp.bound_tol:g} % of a bound) between the nodes: the transcription "
        "imposes the joint ranges after every integration substep, not only at the nodes."
    )]  # fmt: skip
    return "\n".join(out)


# Model quantity -> (its label, the throws-table column, deg/s conversion).
MODEL_QUANTITIES = {
    "ball_speed": ("ball speed [m/s]", "release_speed", False),
    "shoulder_rate": ("peak shoulder flexion rate [deg/s]", "peak_rate1", True),
    "elbow_rate": ("peak elbow rate [deg/s]", "peak_rate2", True),
    "wrist_rate": ("peak wrist rate [deg/s]", "peak_rate3", True),
    "shoulder_torque": ("peak shoulder torque [N m]", "peak_tau1", False),
    "elbow_torque": ("peak elbow torque [N m]", "peak_tau2", False),
    "wrist_torque": ("peak wrist torque [N m]", "peak_tau3", False),
}
# Why a model value can lie outside a comparable human range (what the model leaves out).
REASONS = {
    ("ball_speed", "low"): "the arm-only model has no trunk or legs, which generate most of a "
    "pitch's work (Roach & Lieberman 2014), and no shoulder axial rotation",
    ("ball_speed", "high"): "the implement is lighter than the compared one",
    ("elbow_rate", "high"): "the torque bounds hold at every speed, while muscle force falls "
    "to zero at its maximal shortening velocity (no force-velocity limit here)",
    ("elbow_rate", "low"): "the planar arm lacks the trunk rotation and humeral rotation that "
    "drive the elbow's extension in a pitch",
    ("wrist_torque", "high"): "the bound sits at the published strength",
}


# The same for the muscle-driven throw (its torques do fall with speed).
MUSCLE_REASONS = {
    **REASONS,
    ("ball_speed", "low"): "besides the missing trunk, legs and shoulder axial rotation, the "
    "muscles' force falls as they shorten faster (force-velocity), which the torque bounds "
    "ignore",
    ("elbow_rate", "high"): "the planar muscle set drives a light forearm and hand with no "
    "trunk to load it",
    ("wrist_torque", "low"): "a throw's peak wrist torque is a dynamic value at speed, not "
    "the isometric strength the source measured",
    ("wrist_torque", "high"): "the lumped wrist and finger muscles' moment-arm sum exceeds "
    "the measured isometric strength at that posture",
}


def _model_value(r, quantity: str) -> float:
    _, col, deg = MODEL_QUANTITIES[quantity]
    return math.degrees(r[col]) if deg else float(r[col])


def _short(source: str) -> str:
    """A citation's authors and year ("Pappas, Zawacki & Sullivan 1985, Am J ..." ->
    "Pappas, Zawacki & Sullivan 1985")."""
    m = re.match(r"^(.*?\b(?:19|20)\d\d)\b", source)
    return m.group(1) if m else source


def plausibility_block(params, throws: pd.DataFrame, muscle=None) -> str:
    """The model's main throws beside each published value of ``ocp.literature``, and a
    sentence for every model value outside a comparable published range; ``muscle``: the
    solved muscle-driven rows, a column of their own."""
    main = throws[throws.problem == "throw"]
    if muscle is not None and len(muscle[muscle.status == "ok"]):
        ok = muscle[muscle.status == "ok"]
        main = pd.concat([main, ok.assign(body=ok.body + " muscle-driven")], ignore_index=True)
    bodies = list(main.body)
    out = [f"| quantity | model ({' / '.join(bodies)}) | published | who / task | measured | "
           "same quantity | source | checked |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    notes = []
    for lit in params.ocp.literature:
        label = MODEL_QUANTITIES[lit.quantity][0]
        vals = [_model_value(r, lit.quantity) for _, r in main.iterrows()]
        pub = f"{lit.low:g}" if lit.low == lit.high else f"{lit.low:g}-{lit.high:g}"
        out.append(f"| {label} | {' / '.join(f'{v:,.1f}' for v in vals)} | {pub} | {lit.task} | "
                   f"{lit.measured} | {'yes' if lit.comparable else 'no'} | {lit.source} | "
                   f"{lit.status} |")  # fmt: skip
        for body, v in zip(bodies, vals):
            side = "high" if v > lit.high * 1.001 else "low" if v < lit.low * 0.999 else None
            if not lit.comparable or side is None:
                continue
            reasons = MUSCLE_REASONS if body.endswith("muscle-driven") else REASONS
            why = reasons.get((lit.quantity, side), "see the scope statement above")
            notes.append(f"The {body} body's {label.split(' [')[0]} ({v:,.1f}) is "
                         f"{'above' if side == 'high' else 'below'} {_short(lit.source)}'s "
                         f"{pub}: {why}.")  # fmt: skip
    out += ["", *notes] if notes else []
    out += ["", (
        "Rows marked \"same quantity: no\" measure a different rotation (humeral internal "
        "rotation, elbow varus) or a different implement and are shown for scale only. "
        "No published wrist flexion rate or joint power of a pitch was found "
        "(docs/throw_literature.md, section 6), so the model's are not compared."
    )]  # fmt: skip
    return "\n".join(out)


def timing_block(release: pd.DataFrame | None) -> str:
    """Range loss when the ball leaves dT early or late along the same movement."""
    if release is None or not len(release):
        return "No release-timing rows."
    offs = sorted(release.offset.unique())
    out = ["| body | problem | " + " | ".join(f"{1e3 * o:+g} ms" for o in offs) + " |",
           "|---|---|" + "---|" * len(offs)]  # fmt: skip
    for (problem, body), df in release.groupby(["problem", "body"], sort=False):
        by = dict(zip(df.offset, df.range_loss))
        out.append(
            f"| {body} | {problem} | " + " | ".join(_f(by.get(o), ".3g") for o in offs) + " |"
        )
    late = sum(
        df[df.offset == offs[-1]].range_loss.iloc[0] > df[df.offset == offs[0]].range_loss.iloc[0]
        for _, df in release.groupby(["problem", "body"], sort=False)
    )
    n = release.groupby(["problem", "body"]).ngroups
    out += ["", (f"Range loss [m] when the ball leaves at T + dT instead of T along the same "
                 "movement (after T the last torque is held), flown with the same drag; a "
                 f"release {1e3 * offs[-1]:g} ms late costs more than one {1e3 * offs[-1]:g} ms "
                 f"early in {late} of {n} throws.")]  # fmt: skip
    return "\n".join(out)


def unforced_block(bvp: pd.DataFrame, reaches: pd.DataFrame, radius: float) -> str:
    """Each reach beside the unforced BVP of the same row and convention (bvp.parquet,
    without its convergence-study re-solves): how many solver runs converged and how many
    distinct omega(0) they found (``study.bvp.tables.cluster`` at ``radius`` [rad/s])."""
    if "role" in bvp:
        bvp = bvp[bvp.role != "convergence"]
    rows, summary = [], {}
    for (case, conv), df in bvp.groupby(["case", "convention"], sort=False):
        w = df[df.converged.astype(bool)][OMEGA0].to_numpy(dtype=float)
        n = len(set(cluster(w[np.all(np.isfinite(w), axis=1)], radius)))
        forced = reaches[(reaches.problem == f"reach {case}") & (reaches.convention == conv)]
        status = forced.status.iloc[0] if len(forced) else "not run"
        rows.append(f"| {case} | {conv} | {len(df)} | {len(w)} | {n} | {status} |")
        kind = "none" if n == 0 else ("one" if n == 1 else "several")
        summary.setdefault(conv, {"none": [], "one": [], "several": []})[kind].append(case)
    lines = []
    for conv, kinds in summary.items():
        total = sum(len(v) for v in kinds.values())
        parts = [
            f"{len(kinds[k])} with {label} ({', '.join(kinds[k])})"
            for k, label in (("none", "no solution"), ("several", "several"), ("one", "one"))
            if kinds[k]
        ]
        lines.append(
            f"Unforced, {conv}: of {total} rows, the BVP solvers found " + "; ".join(parts)
            + " (found by the study's search, not proven to exist or not)."
        )  # fmt: skip
    values = {"radius": f"{radius:g}", "rows": "\n".join(rows), "summary": "\n".join(lines)}
    return render(UNFORCED_TEMPLATE, values).rstrip("\n")


def reach_findings(params, reaches: pd.DataFrame, traj: pd.DataFrame | None = None) -> list[str]:
    """How many reaches converge, meet the replay target (hanging), and diverge open loop
    (upright), each sentence from the table."""
    ok = reaches[reaches.status == "ok"]
    none = {c.case for c in params.bvp.cases if c.paper.lower().startswith("no solution")}
    solved_none = sorted({p.split()[1] for p in ok.problem} & none)
    out = [
        f"IPOPT converged on {len(ok)} of {len(reaches)} reaches"
        + (f", including {', '.join(solved_none)}, for which the paper reports no solution of "
           "the unforced problem." if solved_none else ".")
    ]  # fmt: skip
    hang = reaches[reaches.convention == "hanging"]
    if len(hang):
        tgt = params.ocp.replay.target
        miss = hang[~(hang.replay_dtheta <= tgt)]
        out.append(
            f"Replayed through Arm3.fmu, {len(hang) - len(miss)} of {len(hang)} hanging "
            f"reaches meet the {tgt:g} rad target (worst {hang.replay_dtheta.max():.2e} "
            "rad) on their refined meshes (next subsection)"
            + ("; " + ", ".join(miss.problem.str.split().str[1]) + " do not." if len(miss) else ".")
        )  # fmt: skip
    out += strength_flags(params, reaches, traj)
    up = reaches[(reaches.convention == "upright") & reaches.divergence_rate.notna()]
    if len(up):
        ratio = (up.divergence_rate / up.ftle).median()
        out.append(
            f"Upright, an initial offset of {params.ocp.replay.upright_delta:g} rad in "
            f"the open-loop replay grows over the first {up.rate_horizon.median():.2g} s "
            f"(median) at a median {up.divergence_rate.median():.2f} "
            f"1/s, {ratio:.2f} times the FTLE along the optimal trajectory (median "
            f"{up.ftle.median():.2f} 1/s): open-loop torques cannot hold the inverted "
            "arm on its optimal path (no upright closed loop is run here)."
        )
    return out


def strength_flags(params, reaches: pd.DataFrame, traj: pd.DataFrame | None = None) -> list[str]:
    """One sentence per reach whose torque at a joint exceeds that direction's bound
    (``ocp.throw.tau_flexion`` for tau_i > 0, ``tau_extension`` for tau_i < 0, each with its
    source in the throw subsection): a movement beyond the cited strength. The signed peaks
    come from the dense trajectories (``traj``); without them, the peak |tau| against the
    weaker direction's bound."""
    t = params.ocp.throw
    names = ("shoulder", "elbow", "wrist")
    out = []
    for _, r in reaches[reaches.status == "ok"].iterrows():
        over = []
        d = None
        if traj is not None:
            d = traj[(traj.problem == r.problem) & (traj.convention == r.convention)]
        for i, n in enumerate(names):
            if d is not None and len(d):
                hi, lo = float(d[f"tau{i + 1}"].max()), float(d[f"tau{i + 1}"].min())
            else:
                hi = lo = math.nan
            if hi > t.tau_flexion[i]:
                over.append(f"{n} flexion {hi:.0f} N m (bound {t.tau_flexion[i]:g})")
            if -lo > t.tau_extension[i]:
                over.append(f"{n} extension {-lo:.0f} N m (bound {t.tau_extension[i]:g})")
            if d is None or not len(d):
                peak, bound = r[f"peak_tau{i + 1}"], min(t.tau_flexion[i], t.tau_extension[i])
                if peak > bound:
                    over.append(f"{n} {peak:.0f} N m (weaker bound {bound:g})")
        if over:
            out.append(f"Flagged, beyond physiological strength: {r.problem.split()[1]} "
                       f"({r.convention}) needs {', '.join(over)}; the bounds are the throw's "
                       "cited adult strength per direction.")  # fmt: skip
    return out


def reach_block(
    params, reaches: pd.DataFrame, bvp: pd.DataFrame | None, traj: pd.DataFrame | None = None
) -> str | None:
    """The reach subsection: one row per reach, the unforced comparison, the findings."""
    if not len(reaches):
        return None
    rows = []
    for _, r in reaches.iterrows():
        peak = max(r.peak_tau1, r.peak_tau2, r.peak_tau3)
        rows.append(
            f"| {r.problem.split()[1]} | {r.convention} | {r.status} | {r.iterations_total} | "
            f"{_substeps(r)} ({r.scheme}) | {_f(r.objective, '.4g')} | {_f(peak, '.3g')} | "
            f"{_f(r.reint_dtheta, '.2e')} | {_f(r.replay_dtheta, '.2e')} | "
            f"{_f(r.divergence_rate)} | {_f(r.ftle)} |"
        )
    radius = params.bvp.branches.radius
    return render(REACH_TEMPLATE, {
        "reintegration": REINTEGRATION,
        "rows": "\n".join(rows),
        "unforced": unforced_block(bvp, reaches, radius) if bvp is not None and len(bvp) else None,
        "findings": "\n".join(reach_findings(params, reaches, traj)),
    }).rstrip("\n")  # fmt: skip


def refinement_sentences(refine: pd.DataFrame, target: float) -> tuple[str, str]:
    """How the FMU replay difference falls as the mesh refines, and how the optimum moves."""
    keys = ["problem", "body"]
    by = refine.groupby(keys, sort=False)
    first, last = by.head(1).set_index(keys), by.tail(1).set_index(keys)
    growth = (last.total_substeps / first.total_substeps).median()
    replay = (
        f"On the first mesh the FMU replay differs by a median {first.replay_dtheta.median():.1e}"
        f" rad (worst {first.replay_dtheta.max():.1e}); on the last, after a median "
        f"{int((by.size() - 1).median())} refinement level(s) "
        f"that multiply the total substeps by a median {growth:.1f}, by a median "
        f"{last.replay_dtheta.median():.1e} rad (worst {last.replay_dtheta.max():.1e}): "
        f"{int(last.meets_target.sum())} of {len(last)} problems meet the {target:g} rad target."
    )
    rel = ((last.objective - first.objective) / first.objective).abs()
    multi = by.filter(lambda d: len(d) > 2)
    settled = ""
    if len(multi):
        tail = multi.groupby(keys, sort=False).tail(2).groupby(keys, sort=False).objective
        settle = (tail.agg(lambda o: abs(o.iloc[1] - o.iloc[0]) / abs(o.iloc[0]))).max()
        settled = f", and by at most {settle:.1e} (relative) between a problem's last two levels"
    optimum = (
        f"The optimum itself moves with the mesh: the objective changes by up to "
        f"{rel.max():.1%} from the first mesh to the last ({' '.join(rel.idxmax())}){settled}: "
        "the coarse optimum partly rides on its own integration error."
    )
    return replay, optimum


def refinement_block(params, refine: pd.DataFrame) -> str | None:
    """The refinement subsection: one row per level of every hanging problem, and how the
    FMU replay difference falls as the mesh refines (numbers from ``refine``)."""
    if not len(refine):
        return None
    rp, rf = params.ocp.replay, params.ocp.refine
    rows = [
        f"| {r.problem} | {r.body} | {r.level} | {r.scheme} | {_substeps(r)} | "
        f"{r.total_substeps} | {_f(r.objective, '.7g')} | {_f(r.max_local_error, '.1e')} | "
        f"{_f(r.reint_dtheta, '.2e')} | {_f(r.replay_dtheta, '.2e')} |"
        for _, r in refine.iterrows()
    ]
    replay, optimum = refinement_sentences(refine, rp.target)
    return render(REFINEMENT_TEMPLATE, {
        "schemes": str(list(rf.schemes)),
        "defect_integrator": DEFECT_INTEGRATOR,
        "defect_tol": sci(rf.defect_tol),
        "stop_fraction": f"{rf.stop_fraction:g}",
        "target": f"{rp.target:g}",
        "reintegration": REINTEGRATION,
        "rows": "\n".join(rows),
        "replay_sentence": replay,
        "optimum_sentence": optimum,
    }).rstrip("\n")  # fmt: skip


def _ci(r, spec=".3g") -> str:
    """A robustness row's mean and interval, "mean [low, high]"."""
    if not math.isfinite(r["ci_low"]):
        return f"{r['mean']:{spec}}"
    return f"{r['mean']:{spec}} [{r['ci_low']:{spec}}, {r['ci_high']:{spec}}]"


SIZE_UNITS = {"body": "rel", "torque": "N m", "initial": "rad, rad/s"}


def sensitivity_block(robust: pd.DataFrame | None, c) -> str | None:
    """Open- against closed-loop range spread per perturbation group across seeds (means
    with t-intervals, ``study.ocp.robustness``), the perfect-tracking share of the body
    groups, and what the rows do and do not say."""
    if robust is None or not len(robust):
        return None
    by = {(g, float(z), q): r for g, z, q, r in
          zip(robust.grid, robust["size"], robust.quantity, robust.to_dict("records"))}  # fmt: skip
    groups = list(dict.fromkeys(zip(robust.grid, robust["size"].astype(float))))
    level = f"{100 * robust.confidence.iloc[0]:g} %"
    out = [f"| perturbation | size | seeds x members | open-loop spread [m] ({level} CI) | "
           f"closed-loop spread [m] ({level} CI) | seeds with closed > open | perfect-tracking "
           f"spread [m] ({level} CI) | perfect / closed ({level} CI) |",
           "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    lower, higher, same, pairs, above = [], [], [], 0, 0
    for g, z in groups:
        o, cl, d = by[g, z, "open"], by[g, z, "closed"], by[g, z, "closed_minus_open"]
        perf = by.get((g, z, "perfect")) if g == "body" else None
        share = by.get((g, z, "perfect_share"))
        label = f"{g} {z:g} {SIZE_UNITS[g]}"
        cells = [f"{o['seeds']} x {o['members']}", _ci(o), _ci(cl),
                 f"{d['positive']} of {d['seeds']}", _ci(perf) if perf else "-",
                 _ci(share, ".2f") if share else "-"]  # fmt: skip
        out.append(f"| {g} | {z:g} {SIZE_UNITS[g]} | " + " | ".join(cells) + " |")
        pairs, above = pairs + d["seeds"], above + d["positive"]
        if not math.isfinite(d["ci_low"]):
            continue  # one seed: no interval, the group is in no verdict
        if d["ci_high"] < 0:
            lower.append(label)
        elif d["ci_low"] > 0:
            higher.append(label)
        else:
            same.append(label)
    n_seeds = int(robust.seeds.max())
    out += ["", (
        f"Spread: max - min of the throw's range over one seed's members; per group the mean "
        f"over {n_seeds} seeds (seed s draws its members from numpy default_rng([{c.seed}, s])) "
        f"with its {level} t-interval, mean +- t(n - 1) SD / sqrt(n). Every member runs the "
        "native arm open loop (the optimal torques, plus the disturbance) and closed loop "
        "(Arm3TrackerNative in the fmpy loop); the body members scale "
        f"{', '.join(c.body_fields)} each by 1 + rel U(-1, 1)."
    ), "", verdict_sentence(lower, higher, same, pairs, above, level)]  # fmt: skip
    perfect = perfect_sentence(by, groups, level)
    if perfect:
        out += ["", perfect]
    out += ["", (
        "These rows describe this tracker (its gains, one communication step of delay) on "
        "this throw. The paper tested the bare pendulum, open loop, and found it sensitive; "
        "a controlled arm is a different system, and nothing here tests the paper's claim."
    )]  # fmt: skip
    return "\n".join(out)


def verdict_sentence(lower, higher, same, pairs: int, above: int, level: str) -> str:
    """Where the closed loop's spread is smaller or larger than the open loop's, by the
    interval of their per-seed difference (groups with an interval only)."""
    n = len(lower) + len(higher) + len(same)
    parts = [f"the closed loop spreads the range less than the open loop in {len(lower)} of "
             f"{n} groups" + (f" ({', '.join(lower)})" if lower else "")]  # fmt: skip
    if higher:
        parts.append(f"more in {len(higher)} ({', '.join(higher)})")
    if same:
        parts.append(f"in {len(same)} the interval of the difference includes 0")
    return (
        f"By the {level} interval of the per-seed difference closed - open spread, "
        + "; ".join(parts)
        + f". Seed by seed, the closed-loop spread exceeds the open-loop one in {above} of "
        f"{pairs} seed-group pairs."
    )


def perfect_sentence(by: dict, groups, level: str) -> str | None:
    """The share of each body group's closed-loop spread that perfect tracking leaves."""
    parts = []
    for g, z in groups:
        share, perf = by.get((g, z, "perfect_share")), by.get((g, z, "perfect"))
        if g == "body" and share and perf:
            parts.append(f"+-{100 * z:g} %: {_ci(perf)} m, a share {_ci(share, '.2f')} of the "
                         "closed-loop spread")  # fmt: skip
    if not parts:
        return None
    return (
        "Perfect joint tracking (the reference joint angles and rates prescribed exactly on "
        "each perturbed body) still spreads the range, because the segment lengths move the "
        f"hand and the grip point: {'; '.join(parts)} (means, {level} t-intervals). That "
        "part of the body-group spread no joint-space tracker can remove; it needs a "
        "reference re-planned for the body."
    )


def match_sentence(ok: pd.DataFrame, tol: float) -> str | None:
    """The nominal rows against the OCP: what the match does test (the masters, the SSP as
    a file) and what it does not (the feedback: on the reference it is ~0)."""
    if not len(ok):
        return None
    worst = max(ok.speed_rel.max(), ok.range_rel.max())
    dy = ok.set_index("master").dy_libcosim
    return (
        f"All {len(ok)} runs' release speed and range are "
        f"{'within' if worst <= tol else 'outside'} {tol:.0%} of the OCP (worst relative "
        f"difference {worst:.1e}); the fmpy loop on the same native FMUs agrees with libcosim "
        f"to {dy.get('fmpy', math.nan):.1e} in the state, the pythonfmu pair to "
        f"{dy.get('fmpy, pythonfmu', math.nan):.1e}. On the reference the tracker's output "
        f"differs from the feed-forward by at most {ok.feedback_max.max():.1e} N m: these rows "
        "test the masters and the file, not the feedback."
    )


def feedback_sentence(off: pd.DataFrame, tol: float) -> str | None:
    """The feedback check: the SSP from an offset start in libcosim, against the open loop."""
    lc = off[(off.master == "libcosim") & (off.status == "ok")]
    if not len(lc):
        return None
    r = lc.iloc[0]
    open_rel = abs(r.open_speed - r.ocp_speed) / r.ocp_speed
    dy = off.set_index("master").dy_libcosim.get("fmpy", math.nan)
    return (
        f"The feedback, tested: the same file with the arm's start parameters offset by "
        f"{r.start_offset:g} (rad, rad/s, a seeded direction of the six states) releases in "
        f"libcosim at {r.release_speed:.2f} m/s, {r.speed_rel:.1e} relative from the OCP "
        f"({'within' if r.speed_rel <= tol else 'outside'} {tol:.0%}; range {r.range:.1f} m, "
        f"{r.range_rel:.1e}), where the optimal torques alone from that start release at "
        f"{r.open_speed:.2f} m/s ({open_rel:.1e}; range {r.open_range:.1f} m); the tracker's "
        f"feedback reaches {r.feedback_max:.3g} N m, and the fmpy loop agrees with libcosim to "
        f"{dy:.1e}."
    )


def closed_loop_block(params, nominal: pd.DataFrame | None, sens, robust=None) -> str | None:
    """The closed-loop subsection: nominal match per master, the feedback check off the
    reference, the sensitivity across seeds (``robust``; ``sens`` is its member table)."""
    if nominal is None or not len(nominal):
        return None
    c = params.ocp.closed_loop
    has = "release_speed" in nominal
    off = nominal.start_offset.fillna(0) > 0 if "start_offset" in nominal else nominal.master == ""
    rows = [
        f"| {r.master} | {r.status} | {r.release_speed:.6g} | {r.ocp_speed:.6g} | "
        f"{r.range:.6g} | {r.ocp_range:.6g} | {r.speed_rel:.1e} | {r.range_rel:.1e} |"
        if r.status == "ok" and has
        else f"| {r.master} | {r.status}: {r.message} | | | | | | |"
        for _, r in nominal[~off].iterrows()
    ]
    ok = nominal[~off & (nominal.status == "ok")] if has else nominal.iloc[0:0]
    _, native = tracker_parameters(params)
    return render(CLOSED_LOOP_TEMPLATE, {
        "body": c.body, "Kp": str(list(c.Kp)), "Kd": str(list(c.Kd)),
        "bounds": ", ".join(f"{n} [{native[f'tau_min{i}']:g}, {native[f'tau_max{i}']:g}]"
                            for i, n in enumerate(("shoulder", "elbow", "wrist"), 1)),
        "tau_sym": str(list(tracker_saturation(params))), "rows": "\n".join(rows),
        "match": match_sentence(ok, c.match_tol) if len(ok) else None,
        "feedback": feedback_sentence(nominal[off], c.match_tol) if has else None,
        "sensitivity": sensitivity_block(robust, c),
    }).rstrip("\n")  # fmt: skip


def ocp_section(
    params,
    table: pd.DataFrame,
    refine: pd.DataFrame,
    figures: list[str],
    nominal: pd.DataFrame | None = None,
    sens: pd.DataFrame | None = None,
    bvp: pd.DataFrame | None = None,
    ms: pd.DataFrame | None = None,
    release: pd.DataFrame | None = None,
    traj: pd.DataFrame | None = None,
    robust: pd.DataFrame | None = None,
    muscles: dict | None = None,
) -> str:
    """The whole section from the ocp tables (``bvp``: bvp.parquet, for the reaches'
    unforced comparison; ``robust``: ocp_robustness.parquet; ``muscles``: the ocp_muscles
    tables ``table``, ``multistart``, ``ssp``, or None)."""
    from study.ocp.muscle_report import muscle_block

    o = params.ocp
    mus = muscles or {}
    throws = table[table.problem.str.startswith("throw")]
    return render(TEMPLATE, {
        "schemes": ", then ".join(SCHEME_NAMES[s] for s in o.refine.schemes),
        "ipopt_tol": f"{o.ipopt.tol:g}",
        "ipopt_max_iter": str(o.ipopt.max_iter),
        "round_digits": str(o.round_digits),
        "throws": throw_block(params, throws, ms, release, traj, mus.get("table")),
        "muscles": muscle_block(params, mus.get("table"), mus.get("multistart"), mus.get("ssp"),
                                throws) if muscles else None,
        "reaches": reach_block(params, table[table.problem.str.startswith("reach")], bvp, traj),
        "refinement": refinement_block(params, refine),
        "closed_loop": closed_loop_block(params, nominal, sens, robust),
        "figures": images(figures) if figures else None,
    })  # fmt: skip
