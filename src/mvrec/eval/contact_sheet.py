"""Contact sheet: one PNG showing every frame's RGB, depth and labelled instance masks.

Uses matplotlib's object API with the Agg canvas (no pyplot, so no global state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mvrec.data import Sequence
from mvrec.errors import InputError

__all__ = ["write_contact_sheet"]


def _mask_rgb(mask: np.ndarray) -> np.ndarray:
    """A colour per label (0 = black), stable across frames."""
    ids = mask.astype(np.int64)
    hue = (ids * 0.618033988749895) % 1.0
    import matplotlib.colors as mcolors

    rgb = mcolors.hsv_to_rgb(np.stack([hue, np.full_like(hue, 0.65), np.full_like(hue, 0.95)], axis=-1))
    rgb[ids == 0] = 0.0
    return rgb


def write_contact_sheet(
    sequence: Sequence,
    path: str | Path,
    *,
    max_frames: int = 12,
    max_depth: float | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG grid: one row per frame with RGB, depth (metres) and instance masks.

    Parameters
    ----------
    sequence : Sequence
        Frames (and ground truth, for the masks and object names).
    path : str or Path
        Output PNG.
    max_frames : int, default 12
        At most this many frames, evenly spaced over the sequence.
    max_depth : float, optional
        Upper end of the depth colour scale in metres (default: 99th percentile).
    title : str, optional

    Returns
    -------
    Path
        The file written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if len(sequence) == 0:
        raise InputError("the sequence has no frames to show")
    if max_frames < 1:
        raise InputError(f"max_frames must be ≥ 1; got {max_frames}")
    idx = np.unique(np.linspace(0, len(sequence) - 1, min(max_frames, len(sequence))).round().astype(int))
    depths = [f.depth for f in sequence.frames if f.depth is not None]
    if max_depth is None:
        valid = np.concatenate([d[d > 0] for d in depths]) if depths else np.zeros(0)
        max_depth = float(np.percentile(valid, 99)) if valid.size else 1.0
    gts = sequence.ground_truth
    cols = 3 if gts is not None else 2
    fig = Figure(figsize=(4.0 * cols, 3.1 * len(idx) + (0.4 if title else 0)), dpi=90)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(idx), cols, squeeze=False)
    for row, i in enumerate(idx):
        f = sequence.frames[i]
        ax_rgb, ax_d = axes[row, 0], axes[row, 1]
        if f.rgb is not None:
            ax_rgb.imshow(f.rgb)
        ax_rgb.set_title(f"{f.observer}  t={f.t:.2f} s  (frame {f.index})", fontsize=9)
        if f.depth is not None:
            im = ax_d.imshow(np.where(f.depth > 0, f.depth, np.nan), cmap="viridis", vmin=0, vmax=max_depth)
            fig.colorbar(im, ax=ax_d, fraction=0.046, pad=0.02, label="depth [m]")
        ax_d.set_title("depth (white = no data)", fontsize=9)
        if gts is not None:
            gt = gts[i]
            ax_m = axes[row, 2]
            if gt.instance_mask is not None:
                ax_m.imshow(_mask_rgb(gt.instance_mask))
                for o in gt.objects:
                    ys, xs = np.nonzero(gt.instance_mask == o.instance_id)
                    if len(xs):
                        label = o.model if o.in_database else f"{o.model}*"
                        ax_m.text(
                            float(np.median(xs)),
                            float(np.median(ys)),
                            f"{label}\n{o.visible_fraction:.0%} visible",
                            fontsize=6,
                            ha="center",
                            va="center",
                            color="white",
                            bbox={"facecolor": "black", "alpha": 0.5, "pad": 1, "linewidth": 0},
                        )
            ax_m.set_title("instances (ground truth; * = not in the database)", fontsize=9)
        for ax in axes[row]:
            ax.set_xticks([])
            ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
