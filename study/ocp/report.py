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
    names = ("shoulder", "elbow", "wrist")
    return "; ".join(f"{n} flexion {f:g} N m, extension {e:g} N m"
                     for n, f, e in zip(names, t.tau_flexion, t.tau_extension))  # fmt: skip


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
        f"{p.m3:g} kg); adult, a person of height {a.height:g} m and body mass {a.mass:g} kg "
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
        "multistart": multistart_block(params, ms),
        "dense": dense_block(params, throws),
        "timing": timing_block(release),
        "plausibility": plausibility_block(params, throws, muscle),
    }).rstrip("\n")  # fmt: skip


def multistart_block(params, ms: pd.DataFrame | None) -> str:
    """Per body: starts, converged, best objective, share within, the distinct optima."""
    from study.ocp.multistart import summarize

    m = params.ocp.throw.multistart
    if ms is None or not len(ms):
        return "No multistart was run."
    out = ["| body | starts | converged | best objective [m] | starts within "
           f"{100 * m.within:g} % of it | distinct optima: range [m] (ball speed [m/s], starts) |",
           "|---|---|---|---|---|---|"]  # fmt: skip
    for body, df in ms.groupby("body", sort=False):
        s = summarize(df, within=m.within, distinct=m.distinct)
        opt = "; ".join(f"{o.range:.2f} ({o.release_speed:.2f}, {o.starts})" for o in s.optima)
        out.append(f"| {body} | {s.starts} | {s.converged} | {s.best:.4f} | "
                   f"{100 * s.share_within:.0f} % | {opt} |")  # fmt: skip
    out += ["", (
        f"Starts: seed {m.seed}, start 0 at rest with zero torque, the others random (end "
        "posture, release time, constant torques within the bounds; "
        "study.ocp.throw.throw_start). Each throw above is the best found from that many "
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


def reach_findings(params, reaches: pd.DataFrame) -> list[str]:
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
    out += strength_flags(params, reaches)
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


def strength_flags(params, reaches: pd.DataFrame) -> list[str]:
    """One sentence per reach whose peak |torque| at a joint exceeds that joint's stronger
    direction's bound (``ocp.throw.tau_flexion``/``tau_extension``, adult male strength):
    a movement no such arm can make."""
    t = params.ocp.throw
    names = ("shoulder", "elbow", "wrist")
    bound = [max(a, b) for a, b in zip(t.tau_flexion, t.tau_extension)]
    out = []
    for _, r in reaches[reaches.status == "ok"].iterrows():
        over = [f"{n} {r[f'peak_tau{i + 1}']:.0f} N m (bound {bound[i]:g})"
                for i, n in enumerate(names) if r[f"peak_tau{i + 1}"] > bound[i]]  # fmt: skip
        if over:
            out.append(f"Flagged: {r.problem.split()[1]} ({r.convention}) needs "
                       f"{', '.join(over)}, beyond the strength the throw uses.")  # fmt: skip
    return out


def reach_block(params, reaches: pd.DataFrame, bvp: pd.DataFrame | None) -> str | None:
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
        "findings": "\n".join(reach_findings(params, reaches)),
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


def sensitivity_block(sens: pd.DataFrame | None) -> str | None:
    """Open- against closed-loop range spread per perturbation group, and the verdict on
    the paper's hypothesis of lower sensitivity."""
    if sens is None or not len(sens):
        return None
    out = ["| perturbation | size | members | open-loop range spread [m] | "
           "closed-loop range spread [m] |", "|---|---|---|---|---|"]  # fmt: skip
    ratios = []
    for (grid, size), df in sens.groupby(["grid", "size"], sort=False):
        so = float(np.nanmax(df.open_range) - np.nanmin(df.open_range))
        sc = float(np.nanmax(df.closed_range) - np.nanmin(df.closed_range))
        unit = {"body": "rel", "torque": "N m", "initial": "rad, rad/s"}[grid]
        out.append(f"| {grid} | {size:g} {unit} | {len(df)} | {so:.3g} | {sc:.3g} |")
        if sc > 0:
            ratios.append(so / sc)
    if ratios:
        lower = sum(r > 1 for r in ratios)
        out += ["", (
            f"With the tracker closing the loop, the spread of range is smaller than open "
            f"loop in {lower} of {len(ratios)} perturbation groups (open/closed spread "
            f"ratio {min(ratios):.3g} to {max(ratios):.3g}), from one seed and "
            f"{int(sens.groupby(['grid', 'size']).size().min())} to "
            f"{int(sens.groupby(['grid', 'size']).size().max())} members per group. This is "
            "a property of this tracker on this throw; the paper tested the bare pendulum, "
            "open loop, and found it sensitive."
        )]  # fmt: skip
    return "\n".join(out)


def closed_loop_block(params, nominal: pd.DataFrame | None, sens) -> str | None:
    """The closed-loop subsection: nominal match per master, sensitivity table, conclusion."""
    if nominal is None or not len(nominal):
        return None
    c = params.ocp.closed_loop
    has = "release_speed" in nominal
    rows = [
        f"| {r.master} | ok | {r.release_speed:.6g} | {r.ocp_speed:.6g} | {r.range:.6g} | "
        f"{r.ocp_range:.6g} | {r.speed_rel:.1e} | {r.range_rel:.1e} |"
        if r.status == "ok" and has
        else f"| {r.master} | {r.status}: {r.message} | | | | | | |"
        for _, r in nominal.iterrows()
    ]
    ok = nominal[nominal.status == "ok"] if has else nominal.iloc[0:0]
    match = None
    if len(ok):
        worst = max(ok.speed_rel.max(), ok.range_rel.max())
        match = (
            f"Both masters' release speed and range are "
            f"{'within' if worst <= c.match_tol else 'outside'} {c.match_tol:.0%} of the OCP "
            f"(worst relative difference {worst:.1e}); libcosim and the fmpy loop agree to "
            f"{ok.masters_max_dy.iloc[0]:.1e} in the state."
            + (
                f" On this nominal run the tracker's output differs from the feed-forward by "
                f"at most {ok.feedback_max.max():.1e} N m, so the match re-tests the replay "
                "of the optimal torques through the SSP, not the feedback."
                if "feedback_max" in ok
                else ""
            )
        )
    return render(CLOSED_LOOP_TEMPLATE, {
        "body": c.body, "Kp": str(list(c.Kp)), "Kd": str(list(c.Kd)),
        "tau_max": str(list(tracker_saturation(params))), "rows": "\n".join(rows),
        "match": match, "sensitivity": sensitivity_block(sens),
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
    muscles: dict | None = None,
) -> str:
    """The whole section from the ocp tables (``bvp``: bvp.parquet, for the reaches'
    unforced comparison; ``muscles``: the ocp_muscles tables ``table``, ``multistart``,
    ``ssp``, or None)."""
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
        "reaches": reach_block(params, table[table.problem.str.startswith("reach")], bvp),
        "refinement": refinement_block(params, refine),
        "closed_loop": closed_loop_block(params, nominal, sens),
        "figures": images(figures) if figures else None,
    })  # fmt: skip
