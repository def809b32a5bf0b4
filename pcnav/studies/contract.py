"""The study contract: what a study of variant sweeps implements, and the one run and
writer that serve every such study (budget-curve is one).

A study is its variants and what it makes of their results:

- ``variants_of(cfg)``: the variants the config names (e.g. ``[replay] strategies``);
- ``configure(cfg, variant)``: the config one variant runs;
- ``rows(out_dir, variants)``: its table, from whatever is stored under ``out_dir``;
- ``markdown(rows)``: that table as markdown;
- ``plot(rows, world, fig, ax)``: one world's panel, drawn on the axes it is given (or
  new ones), returning ``(fig, ax)``.

Its runs are ordinary resumable sweeps, one per variant into ``OUT/<variant>/``
(pcnav.experiment.run_variants): the shared backend and result store bring resume,
workers and determinism. Its files: ``NAME.csv``, ``NAME.md`` and ``NAME.png`` (one
panel per world) in OUT.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pcnav.config import Config
from pcnav.errors import PcnavError
from pcnav.experiment.sweep import run_variants
from pcnav.report.tables import write_rows


@dataclass(frozen=True)
class VariantStudy:
    """A study of variant sweeps (module docstring); ``name``: its files' stem;
    ``variants``: what its variants are, for messages; ``panel``: inches per panel."""

    name: str
    variants: str
    columns: tuple[str, ...]
    variants_of: Callable[[Config], list[str]]
    configure: Callable[[Config, str], Config]
    rows: Callable[[Path, list[str]], list[dict]]
    markdown: Callable[[list[dict]], str]
    plot: Callable
    panel: tuple[float, float] = (6.0, 4.4)


def run_study(study: VariantStudy, cfg: Config, out_dir: str | Path, *,
              source: str = "<config>", workers: int | None = None,
              progress: bool = True) -> list[Path]:
    """Run (or resume) every variant's sweep, then write the study's table and figure."""
    variants = {v: study.configure(cfg, v) for v in study.variants_of(cfg)}
    run_variants(variants, out_dir, source=source, workers=workers, progress=progress)
    return write_study(study, out_dir, list(variants))


def write_study(study: VariantStudy, out_dir: str | Path, variants: list[str]) -> list[Path]:
    """NAME.csv, NAME.md and NAME.png in ``out_dir``, from the stored ``variants``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pcnav.report.plots import save_figure

    out_dir = Path(out_dir)
    rows = study.rows(out_dir, variants)
    if not rows:
        raise PcnavError(f"{out_dir}: no stored results of {study.variants} "
                         f"{', '.join(variants)}")
    table_csv, table_md, png = (out_dir / f"{study.name}.{ext}" for ext in ("csv", "md", "png"))
    write_rows(rows, study.columns, table_csv, table_md, study.markdown(rows))
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    fig = Figure(figsize=(study.panel[0] * len(worlds), study.panel[1]), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(worlds), squeeze=False)[0]
    for world, ax in zip(worlds, axes, strict=True):
        study.plot(rows, world, fig=fig, ax=ax)
    save_figure(fig, png)
    return [table_csv, table_md, png]
