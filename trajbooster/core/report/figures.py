"""Figures only the report draws (the shared ones are in :mod:`trajbooster.core.plots`)."""

from __future__ import annotations

from pathlib import Path

from trajbooster.core.plots import _plt

POLICY_COLOR, BAR_COLOR = "tab:blue", "0.65"


def policy_bars(values: dict[str, float], path: Path) -> Path:
    """Horizontal bars of MSE: keys starting with ``policy`` in blue, the simple predictors in grey, each
    bar's value written at its end."""
    from matplotlib.patches import Patch

    plt = _plt()
    names = list(values)
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(names) + 1.4))
    colors = [POLICY_COLOR if n.startswith("policy") else BAR_COLOR for n in names]
    ax.barh(names, [values[n] for n in names], color=colors)
    top = max(values.values()) or 1.0
    for i, n in enumerate(names):
        ax.text(values[n] + 0.01 * top, i, f"{values[n]:.3g}", va="center", fontsize=9)
    ax.invert_yaxis()
    ax.set_xlim(0, top * 1.15)
    ax.set_xlabel("MSE of predicted action chunks (normalised [-1, 1] units; lower is better)")
    ax.legend(handles=[Patch(color=POLICY_COLOR, label="trained policy"),
                       Patch(color=BAR_COLOR, label="simple predictor (no learning)")], loc="lower right", fontsize=9)
    ax.set_title("Held-out action error: policy against simple predictors")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
