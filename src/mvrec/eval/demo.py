"""The main job behind ``mvrec demo`` and ``mvrec show``.

The demo simulates a short tabletop sequence and writes its contact sheet, then runs each
finished pipeline on a small scenario against its single-view baseline, prints the comparison
and saves the plots in the same folder.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from mvrec.eval.contact_sheet import write_contact_sheet

__all__ = ["run_demo", "show_folder"]

ProgressFn = Callable[[int, int], None]


def show_folder(folder: str | Path, *, out: str | Path | None = None, max_frames: int = 12) -> Path:
    """Read a sequence folder (BOP layout) and write its contact sheet PNG.

    Parameters
    ----------
    folder : path
        Written by ``mvrec simulate`` or :func:`mvrec.data.bop.write_bop_dataset`.
    out : path, optional
        PNG to write; default ``folder/contact_sheet.png``.
    max_frames : int, default 12
    """
    from mvrec.data.bop import read_bop_dataset

    sequence, _models = read_bop_dataset(folder)
    target = Path(out) if out is not None else Path(folder) / "contact_sheet.png"
    return write_contact_sheet(sequence, target, max_frames=max_frames, title=str(folder))


def run_demo(out: str | Path = "out/demo", *, seed: int = 0, progress: ProgressFn | None = None) -> str:
    """The main job: simulate, then run every pipeline against its single-view baseline.

    Writes to ``out``: a short tabletop sequence (BOP layout) and its contact sheet, then the
    comparisons of the cooperative belief nets, the odometry HMM, the correspondence
    accumulation (featint) and the Dempster–Shafer scene understanding, each with its plot.

    Returns
    -------
    str
        A short human-readable report of what was written.
    """
    from mvrec.sim.sequence import run_simulate

    out = Path(out)
    sim_dir = out / "tabletop"
    if sim_dir.exists():
        import shutil

        shutil.rmtree(sim_dir)
    run_simulate("tabletop", frames=6, seed=seed, out=sim_dir, progress=progress)
    sheet = show_folder(sim_dir, out=out / "contact_sheet.png")
    from mvrec.eval.cooperative import run_cooperative_demo

    cooperative = run_cooperative_demo(out, seed=seed, progress=progress)
    from mvrec.eval.odometry import run_odometry_demo

    odometry = run_odometry_demo(out, seed=seed, progress=progress)
    from mvrec.eval.featint import run_featint_demo

    featint = run_featint_demo(out, seed=seed, progress=progress)
    from mvrec.eval.ignorance import run_ignorance_demo

    ignorance = run_ignorance_demo(out, seed=seed, progress=progress)
    return (
        f"simulated tabletop sequence: {sim_dir}\ncontact sheet: {sheet}\n"
        f"{cooperative}\n{odometry}\n{featint}\n{ignorance}"
    )
