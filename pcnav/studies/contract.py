"""The study contract: what a study implements, and the one run and writer that serve
every study (budget-curve, noise-sweep, generalization, compare-rl).

A study is its variants, perhaps units of its own, and what it makes of their results:

- ``load(path, overrides)``: its config from one reading of the file: ``(cfg, section)``,
  the experiment config and the study's own section (``[rl]``; None for a study without
  one);
- ``variants_of(cfg)``: the variants the config names (e.g. ``[replay] strategies``);
- ``configure(cfg, variant)``: the config one variant runs;
- ``units`` (:class:`StudyUnits`, optional): its runs that are not trials (compare-rl's
  PPO runs), planned once its variants are stored;
- ``rows(folder)``: its table, from whatever is stored in its :class:`StudyFolder`;
- ``markdown(rows, folder)``: that table as markdown;
- ``plot(rows, world, folder, fig, ax)``: one world's panel, drawn on the axes it is
  given (or new ones), returning ``(fig, ax)``; or, for a figure that is not one panel
  per world, ``figure(rows, folder)``: the whole figure (noise-sweep's two panels against
  the level, generalization's two per world class).

Its runs are ordinary resumable sweeps, one per variant into ``OUT/<variant>/``
(pcnav.experiment.sweep.run_variants), and its units, into ``OUT/units.sqlite``
(pcnav.experiment.units.run_units): the shared backend and result stores bring
resume, workers, Dask and determinism. Its files: ``NAME.csv``, ``NAME.md`` and
``NAME.png`` (one panel per world, or its ``figure``) in OUT (or its ``figure_folder``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pcnav.config import Config, load_config
from pcnav.errors import PcnavError
from pcnav.experiment.folder import check_out_dir
from pcnav.experiment.sweep import run_variants, validate
from pcnav.experiment.units import UNITS_FILE, UnitStore, run_units
from pcnav.report.tables import write_rows


@dataclass(frozen=True)
class StudyFolder:
    """A study's results folder as its units, table and figure see it: where it is, the
    variants stored in it, the config and the study's own section (None: none)."""

    path: Path
    variants: list[str]
    cfg: Config
    section: Any = None


def _nothing_needed() -> None:
    return None


@dataclass(frozen=True)
class StudyUnits:
    """A study's runs that are not trials, each stored whole in ``OUT/units.sqlite``.

    ``identity(folder)``: ``(identity, defaults)``, what a stored unit must have been run
    under (checked before any work; a key a store lacks matches at its default);
    ``plan(folder, session)``: every unit (a pcnav.experiment.units.UnitPlan), planned
    once the variants' sweeps are stored (``session``: the config's, validated);
    ``requires()``: raises PcnavError naming what the units need and this installation
    lacks (an extra); ``what``: their name in messages.
    """

    identity: Callable[[StudyFolder], tuple[dict, dict]]
    plan: Callable
    requires: Callable[[], None] = _nothing_needed
    what: str = ""


def load_plain(path: str | Path, overrides: list) -> tuple[Config, None]:
    """A study's config without a section of its own: load_config's."""
    return load_config(path, overrides), None


@dataclass(frozen=True)
class Study:
    """A study (module docstring); ``name``: its files' stem; ``variants``: what its
    variants are, for messages; ``plot`` or ``figure``: its figure, one panel per world
    or drawn whole (exactly one of the two); ``panel``: inches per panel; ``panels``: the
    rows' column that names a panel's world; ``shared_axes``: its panels share their
    axes; ``figure_legend``: one legend below the panels instead of one in each;
    ``figure_folder``: the folder of NAME.png in OUT ('': OUT itself)."""

    name: str
    variants: str
    columns: tuple[str, ...]
    variants_of: Callable[[Config], list[str]]
    configure: Callable[[Config, str], Config]
    rows: Callable[[StudyFolder], list[dict]]
    markdown: Callable[[list[dict], StudyFolder], str]
    plot: Callable | None = None
    panel: tuple[float, float] = (6.0, 4.4)
    load: Callable[[str | Path, list], tuple[Config, Any]] = load_plain
    units: StudyUnits | None = None
    panels: str = "world"
    shared_axes: bool = False
    figure_legend: bool = False
    figure: Callable[[list[dict], StudyFolder], Any] | None = None
    figure_folder: str = ""

    def __post_init__(self) -> None:
        if (self.plot is None) == (self.figure is None):
            raise TypeError(f"study {self.name}: give plot (one panel per world) or "
                            "figure (the whole figure), not both or neither")


def study_folder(study: Study, out_dir: str | Path, cfg: Config,
                 section: Any = None) -> StudyFolder:
    """The folder of ``study`` run with ``cfg`` (and its own ``section``) into ``out_dir``."""
    return StudyFolder(Path(out_dir), list(study.variants_of(cfg)), cfg, section)


def run_study(study: Study, cfg: Config, out_dir: str | Path, *, section: Any = None,
              source: str = "<config>", workers: int | None = None,
              scheduler: str | None = None, progress: bool = True) -> list[Path]:
    """Run (or resume) every variant's sweep and the study's units, then write its table
    and figure: on ``workers`` local processes, or on the Dask cluster at ``scheduler``.
    A folder that holds units of another config is refused before any work."""
    folder = study_folder(study, out_dir, cfg, section)
    variants = {v: study.configure(cfg, v) for v in folder.variants}
    units = study.units
    if units is not None:
        units.requires()
        check_out_dir(folder.path, study=True)
        identity, defaults = units.identity(folder)
        UnitStore.check(folder.path / UNITS_FILE, identity, defaults)
    run_variants(variants, out_dir, source=source, workers=workers, scheduler=scheduler,
                 progress=progress)
    if units is not None:
        session = validate(cfg, source)
        try:
            planned = replace(folder, cfg=session.cfg)  # the worlds by their files
            run_units(units.plan(planned, session), folder.path, identity, defaults,
                      cfg=session.cfg, workers=workers, scheduler=scheduler,
                      progress=progress, what=units.what)
        finally:
            session.close()
    return write_study(study, folder)


def write_study(study: Study, folder: StudyFolder) -> list[Path]:
    """NAME.csv, NAME.md and NAME.png in the folder, from what is stored there."""
    from pcnav.report.plots import save_figure

    out_dir = folder.path
    rows = study.rows(folder)
    if not rows:
        raise PcnavError(f"{out_dir}: no stored results of {study.variants} "
                         f"{', '.join(folder.variants)}")
    table_csv, table_md = (out_dir / f"{study.name}.{ext}" for ext in ("csv", "md"))
    png = out_dir / study.figure_folder / f"{study.name}.png"
    png.parent.mkdir(exist_ok=True)
    write_rows(rows, study.columns, table_csv, table_md, study.markdown(rows, folder))
    fig = (study.figure(rows, folder) if study.figure is not None
           else _panel_per_world(study, rows, folder))
    save_figure(fig, png)
    return [table_csv, table_md, png]


def _panel_per_world(study: Study, rows: list[dict], folder: StudyFolder) -> Any:
    """The figure of a study that draws one panel per world (``plot``), side by side."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pcnav.report.plots import legend_below

    worlds = list(dict.fromkeys(r[study.panels] for r in rows))
    fig = Figure(figsize=(study.panel[0] * len(worlds), study.panel[1]), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(worlds), squeeze=False, sharex=study.shared_axes,
                        sharey=study.shared_axes)[0]
    for world, ax in zip(worlds, axes, strict=True):
        study.plot(rows, world, folder, fig=fig, ax=ax)
    if study.figure_legend:
        handles: dict = {}
        for ax in axes:
            handles.update(zip(*reversed(ax.get_legend_handles_labels()), strict=True))
        legend_below(fig, list(handles.values()), list(handles.keys()))
    return fig
