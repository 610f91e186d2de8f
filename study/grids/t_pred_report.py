"""The report's t_pred over integrators (``study.grids.t_pred``'s table ``t_pred.parquet``):
per (convention, integrator, tolerance pair) the range over the cases, and the sentences
that state the range over all of them, naming the integrators and tolerances."""

from __future__ import annotations

import numpy as np
import pandas as pd

from study.report.markdown import sig, span


def pair_label(rtol: float, tight: float) -> str:
    """'1e-10/1e-11': a tolerance pair (rtol = atol) as the report names it."""
    return f"{rtol:g}/{tight:g}"


def _range(values: pd.Series) -> str:
    """'a-b' [s] over the finite values, or 'never (within the horizon)'."""
    fin = values[np.isfinite(values)]
    return span(fin) if len(fin) else "never"


def range_table(tp: pd.DataFrame) -> pd.DataFrame:
    """One row per (convention, integrator, pair): t_pred over the cases [s]."""
    rows = []
    keys = ["convention", "integrator_label", "rtol", "rtol_tight"]
    for (conv, label, r, rt), g in tp.groupby(keys, sort=False):
        rows.append({
            "convention": conv,
            "integrator": label,
            "rtol = atol, against": pair_label(r, rt),
            "t_pred over the cases [s]": _range(g["t_pred"]),
            "horizon [s]": sig(float(g["horizon"].max())),
            "max diff at 1 s [rad, rad/s]": sig(float(g["diff_1s"].max()), 2),
        })  # fmt: skip
    return pd.DataFrame(rows)


def _names(tp: pd.DataFrame) -> tuple[str, str]:
    """The integrators' labels and the pairs, as lists in the table's order."""
    labels = " and ".join(dict.fromkeys(tp["integrator_label"]))
    pairs = ", ".join(dict.fromkeys(pair_label(a, b) for a, b in zip(tp.rtol, tp.rtol_tight)))
    return labels, pairs


def overall(tp: pd.DataFrame, convention: str) -> str | None:
    """'a-b' [s]: t_pred over every integrator, pair and case of ``convention`` (None:
    no pair parts within the horizon)."""
    v = tp.loc[tp["convention"] == convention, "t_pred"]
    v = v[np.isfinite(v)]
    return span(v) if len(v) else None


def integrators_sentence(tp: pd.DataFrame) -> str:
    """Per convention the range over all integrators and pairs, and where each pair lies."""
    labels, pairs = _names(tp)
    parts = []
    for conv, g in tp.groupby("convention", sort=False):
        rng = overall(tp, conv)
        if rng is None:
            hz = sig(float(g["horizon"].max()))
            parts.append(f"in the {conv} convention no pair parts within {hz} s")
            continue
        each = "; ".join(
            f"{h['integrator'].iloc[0].upper()} {pair_label(r, rt)}: {_range(h['t_pred'])} s"
            for (_, r, rt), h in g.groupby(["integrator", "rtol", "rtol_tight"], sort=False)
        )
        parts.append(f"the {conv} t_pred spans {rng} s ({each})")
    return (
        f"Over the integrators {labels} at the rtol = atol pairs {pairs} (table above), "
        f"{'; '.join(parts)}. t_pred is a horizon of an integration, not of the arm"
        + (": within each integrator the tighter pair parts later" if later_when_tighter(tp)
           else "")
        + ", and no pair here bounds the predictability of the exact trajectory."
    )  # fmt: skip


def later_when_tighter(tp: pd.DataFrame) -> bool:
    """Whether, per (case, convention, integrator), t_pred never decreases as the pair's
    rtol decreases (inf counts as latest), and rises somewhere."""
    rises = False
    for _, g in tp.groupby(["case", "convention", "integrator"], sort=False):
        v = g.sort_values("rtol", ascending=False)["t_pred"].to_numpy()
        with np.errstate(invalid="ignore"):  # inf - inf: both never part
            step = np.diff(v)
        if np.any(step < 0):
            return False
        rises |= bool(np.any(np.diff(v[np.isfinite(v)]) > 0))
    return rises


def sensitivity_clause(tp: pd.DataFrame | None, convention: str) -> str:
    """' (over DOPRI5 and DOP853 at 1e-10/1e-11, ... it spans a-b s)' for the conclusion;
    '' without the table or a parting pair."""
    if tp is None or overall(tp, convention) is None:
        return ""
    names = " and ".join(dict.fromkeys(n.upper() for n in tp["integrator"]))
    _, pairs = _names(tp)
    return f"; over {names} at the pairs {pairs} it spans {overall(tp, convention)} s"
