"""PNG figures reproducing the paper's Figs 2-7: angles (A) and angular velocities (B)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display; also keeps the PNG bytes independent of the host
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from study.io import atomic_path  # noqa: E402

_THETA = ("theta1", "theta2", "theta3")
_OMEGA = ("omega1", "omega2", "omega3")
_COLORS = ("tab:blue", "tab:orange", "tab:green")


def plot_runs(runs: list[tuple[str, pd.DataFrame, str]], title: str, path: Path, dpi: int) -> Path:
    """Two panels (A: theta [rad], B: omega [rad/s] against t [s]) of one or more runs.

    ``runs`` holds (label, frame with t/theta*/omega* columns, line style); the first run
    is drawn solid, later ones in their style for comparison.
    """
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for label, df, style in runs:
        for i in range(3):
            kw = {"color": _COLORS[i], "linestyle": style, "linewidth": 1.4}
            ax_a.plot(df["t"], df[_THETA[i]], label=f"θ{i + 1} {label}", **kw)
            ax_b.plot(df["t"], df[_OMEGA[i]], label=f"ω{i + 1} {label}", **kw)
    ax_a.set(xlabel="t [s]", ylabel="θ [rad]", title="(A) angular displacement")
    ax_b.set(xlabel="t [s]", ylabel="ω [rad/s]", title="(B) angular velocity")
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=len(runs))
    fig.suptitle(title, fontsize=10)
    with atomic_path(path) as tmp:
        # A fixed Software key and no date keep the PNG reproducible.
        fig.savefig(tmp, format="png", dpi=dpi, metadata={"Software": "arm-pendulum"})
    plt.close(fig)
    return path
