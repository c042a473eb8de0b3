"""The sim-to-real report: report.json, a CED plot and a contact sheet of the worst and best real
predictions per evaluation set (matplotlib, Agg; written atomically)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..io import files
from ..io.paths import atomic_path
from .crops import apply_affine
from .evaluate import Evaluation

CED_MAX = 0.15
"""Right end of the CED plot's inter-ocular NME axis."""


def write_json(path: Path, obj: Any) -> Path:
    """The report as strict JSON (a NaN metric is a bug, not a value)."""
    return files.write_json(path, obj, allow_nan=False)


def _figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (6.0, 4.5)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(nrows, ncols, figsize=size, squeeze=False)


def _save(plt, fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def ced_plot(path: Path, curves: dict[str, np.ndarray], title: str) -> Path:
    """CED (fraction of faces with inter-ocular NME <= e) of each named (N,) error array."""
    plt, fig, ax = _figure()
    e = np.linspace(0.0, CED_MAX, 301)
    for label, errors in curves.items():
        errs = np.sort(np.asarray(errors))
        frac = np.searchsorted(errs, e, side="right") / max(len(errs), 1)
        ax[0, 0].plot(e * 100, frac, label=f"{label} (NME {np.mean(errs) * 100:.2f} %)")
    ax[0, 0].set(xlabel="inter-ocular NME (%)", ylabel="fraction of faces", xlim=(0, CED_MAX * 100), ylim=(0, 1),
                 title=title)
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].legend(loc="lower right", fontsize=8)
    return _save(plt, fig, path)


def contact_sheet(path: Path, evals: Sequence[Evaluation], k: int = 6) -> Path:
    """One row of the ``k`` worst and one of the ``k`` best faces per evaluation set: the network's
    input crop with ground truth (green) and prediction (red)."""
    k = max(1, min(k, min(len(ev.faces) for ev in evals)))
    plt, fig, axes = _figure(2 * len(evals), k, (1.6 * k, 1.75 * 2 * len(evals)))
    for r, ev in enumerate(evals):
        err = np.asarray(ev.metrics()["per_face"])
        order = np.argsort(err)
        for row, which, idx in ((2 * r, "worst", order[::-1][:k]), (2 * r + 1, "best", order[:k])):
            for c, i in enumerate(idx):
                ax = axes[row, c]
                ax.imshow(ev.crops[i], extent=(0, ev.crops.shape[2], ev.crops.shape[1], 0))
                gt, pr = apply_affine(ev.affines[i], ev.gt[i]), apply_affine(ev.affines[i], ev.pred[i])
                ax.scatter(gt[:, 0], gt[:, 1], s=3, c="lime", linewidths=0)
                ax.scatter(pr[:, 0], pr[:, 1], s=3, c="red", linewidths=0)
                ax.set_title(f"{ev.name} {which}\n{ev.faces[i][:14]} {err[i] * 100:.1f}%", fontsize=6)
                ax.axis("off")
    fig.tight_layout()
    return _save(plt, fig, path)
