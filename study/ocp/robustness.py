"""Robustness of the closed loop across seeds: spreads per seed and their t-intervals.

Input: ``ocp_sensitivity.parquet`` (one row per member: seed, grid, size, open_/closed_/
perfect_range [m]). For every perturbation group (grid, size) and seed the *spread* is the
range of the throw's range over that seed's members, max - min [m]; per group, across the
seeds, each spread's mean, SD, min, max and its ``confidence`` t-interval of the mean
(mean +- t_{(1 + confidence) / 2, n - 1} SD / sqrt(n), n seeds; NaN for one seed).

Quantities (one row each per group, ``ocp_robustness.parquet``):

- ``open``, ``closed``, ``perfect``: the spread open loop (the optimal torques), closed loop
  (the tracker) and under perfect tracking (the reference joint angles prescribed exactly:
  only the segment lengths move the ball);
- ``closed_minus_open`` [m]: closed - open spread per seed (``positive``: the seeds where the
  closed loop spreads more);
- ``perfect_share`` [-] (body groups): perfect / closed spread per seed, the share of the
  closed-loop spread that perfect joint tracking cannot remove.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

LOOPS = ("open", "closed", "perfect")
COLUMNS = ["grid", "size", "quantity", "seeds", "members", "mean", "sd", "ci_low", "ci_high",
           "min", "max", "positive", "confidence"]  # fmt: skip


def seed_spreads(sens: pd.DataFrame) -> pd.DataFrame:
    """One row per (grid, size, seed): members and the open/closed/perfect spread [m]
    (NaN members ignored; NaN if fewer than two finite)."""

    def spread(x: pd.Series) -> float:
        x = x.dropna()
        return float(x.max() - x.min()) if len(x) >= 2 else math.nan

    g = sens.groupby(["grid", "size", "seed"], sort=False)
    out = g.size().rename("members").to_frame()
    for loop in LOOPS:
        out[loop] = g[f"{loop}_range"].agg(spread)
    return out.reset_index()


def t_interval(x, confidence: float) -> tuple[float, float, float, float]:
    """(mean, SD, low, high) of the finite values of ``x``: the t-interval of the mean at
    ``confidence``; SD and interval NaN below two values."""
    from scipy import stats

    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if not len(x):
        return (math.nan,) * 4
    mean = float(x.mean())
    if len(x) < 2:
        return mean, math.nan, math.nan, math.nan
    sd = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2, len(x) - 1)) * sd / math.sqrt(len(x))
    return mean, sd, mean - half, mean + half


def summary(sens: pd.DataFrame, confidence: float) -> pd.DataFrame:
    """The robustness table (see the module docstring); empty without members."""
    if sens is None or not len(sens):
        return pd.DataFrame(columns=COLUMNS)
    per = seed_spreads(sens)
    per["closed_minus_open"] = per.closed - per.open
    per["perfect_share"] = np.where(per.grid == "body", per.perfect / per.closed, math.nan)
    rows = []
    for (grid, size), df in per.groupby(["grid", "size"], sort=False):
        for q in (*LOOPS, "closed_minus_open", "perfect_share"):
            x = df[q].to_numpy(dtype=float)
            if not np.isfinite(x).any():
                continue
            mean, sd, lo, hi = t_interval(x, confidence)
            rows.append({
                "grid": grid, "size": float(size), "quantity": q, "seeds": int(len(df)),
                "members": int(df.members.min()), "mean": mean, "sd": sd, "ci_low": lo,
                "ci_high": hi, "min": float(np.nanmin(x)), "max": float(np.nanmax(x)),
                "positive": int((x > 0).sum()), "confidence": float(confidence),
            })  # fmt: skip
    return pd.DataFrame(rows, columns=COLUMNS)
