"""Many small studies run one after another on one executor: the cells of a map.

The sensitivity map (:mod:`.sensitivity`) and the calibration search (:mod:`.calibration`) are
grids of ordinary paired studies, each in its own folder. :func:`run_grid` checks every cell's
folder before the first run (so a bad folder fails at once, not an hour in), then runs the cells in
order; with ``resume`` a cell whose folder holds its study is finished and the others start fresh,
so an interrupted map resumes cell by cell.
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .config import ExperimentConfig
from .runner import StudyResult, run_study
from .study_files import MANIFEST_FILE, check_out_dir

__all__ = ["GridCell", "run_grid"]


@dataclass(frozen=True)
class GridCell:
    """One cell of a grid: a study, its configuration and its folder.

    Attributes:
        experiment: the study name (``adaptive-vs-position``, ...).
        config: the cell's validated configuration.
        out_dir: the cell's folder.
    """

    experiment: str
    config: ExperimentConfig
    out_dir: Path


def run_grid(
    cells: Sequence[GridCell],
    *,
    seed: int,
    executor: cf.Executor,
    resume: bool = False,
    progress: bool = True,
) -> list[StudyResult]:
    """Run every cell (with ``resume``: finish those whose folder holds their study).

    Raises:
        ExperimentError: when a cell's folder holds another study or runs (checked for every cell
            before any run), or when a run fails.
    """
    again = [resume and (cell.out_dir / MANIFEST_FILE).is_file() for cell in cells]
    for cell, finish in zip(cells, again, strict=True):
        check_out_dir(cell.experiment, cell.config, seed, cell.out_dir, finish)
    return [
        run_study(
            cell.experiment,
            cell.config,
            seed=seed,
            out_dir=cell.out_dir,
            executor=executor,
            resume=finish,
            progress=progress,
        )
        for cell, finish in zip(cells, again, strict=True)
    ]
