"""Paired comparison of two sweeps of the same trials (``pcnav compare``): a baseline and
a remedy, for instance Table I without and with ``[replay] actor_bound``.

``pcnav run`` derives a trial's seeds from the world, budget and trial index only, so
trial k of the baseline and trial k of the remedy share their seeds, and their
episodes can be compared pair by pair. Per world and start (episodes 2-4), and pooled
over all of them: the median extra step ratio and quartiles of each sweep, their
capped episodes, the difference of the medians (remedy - baseline) and their ratio
(remedy / baseline), each with a 95 % paired-bootstrap interval (the same resampled
trials for both). A ratio whose baseline median is 0 is inf, or 1 when both are 0
(both optimal).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcnav.errors import PcnavError
from pcnav.experiment.store import ResultStore
from pcnav.files import atomic_path
from pcnav.report.tables import quartiles

POOLED = "all"
"""The world name of the pooled row of :func:`paired_comparison`."""


def _post_replay(rows: list[dict], budget: int) -> dict[tuple[str, int, int], dict]:
    """Episodes 2-4 of ``budget``, by (world, start, trial)."""
    return {(r["world"], r["start"], r["trial"]): r for r in rows
            if r["budget"] == budget and r["episode"] >= 2}


def _ratio(remedy: np.ndarray, baseline: np.ndarray) -> np.ndarray:
    """remedy / baseline elementwise; x / 0 is inf for x > 0 and 1 for x = 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((remedy == 0) & (baseline == 0), 1.0, np.divide(remedy, baseline))


def _compare(keys: list, base: dict, other: dict, rng: np.random.Generator,
             resamples: int) -> dict:
    b = np.array([base[k]["extra_step_ratio"] for k in keys])
    r = np.array([other[k]["extra_step_ratio"] for k in keys])
    draws = rng.integers(len(keys), size=(resamples, len(keys)))
    b_medians, r_medians = np.median(b[draws], axis=1), np.median(r[draws], axis=1)
    low, high = np.percentile(r_medians - b_medians, [2.5, 97.5])
    # nearest rank: interpolating between two infinite ratios would give nan
    ratio_low, ratio_high = np.percentile(_ratio(r_medians, b_medians), [2.5, 97.5],
                                          method="nearest")
    (b1, b2, b3), (r1, r2, r3) = quartiles(b), quartiles(r)
    return {"trials": len(keys), "baseline": (b2, b1, b3), "remedy": (r2, r1, r3),
            "capped_baseline": sum(bool(base[k]["capped"]) for k in keys),
            "capped_remedy": sum(bool(other[k]["capped"]) for k in keys),
            "difference": float(np.median(r) - np.median(b)),
            "interval": (float(low), float(high)),
            "ratio": float(_ratio(np.median(r), np.median(b))),
            "ratio_interval": (float(ratio_low), float(ratio_high))}


def paired_comparison(baseline: list[dict], remedy: list[dict], budget: int, *,
                      seed: int = 0, resamples: int = 2000, pooled: bool = False) -> list[dict]:
    """Episodes 2-4 of two sweeps compared per world and start (see the module docstring).

    baseline/remedy: episode rows (``ResultStore.episode_rows()``); budget: the one
    compared. Only episodes stored in both are used. Each row: world, start, trials
    (pairs), baseline and remedy as (median, Q1, Q3), capped_baseline, capped_remedy,
    difference and interval, ratio and ratio_interval. pooled: add a last row (world
    ``POOLED``, start None) over every pair, the pairs resampled as one set.
    """
    base, other = _post_replay(baseline, budget), _post_replay(remedy, budget)
    common = sorted(base.keys() & other.keys())
    rng = np.random.default_rng(seed)
    out = []
    for world, start in sorted({k[:2] for k in common}):
        keys = [k for k in common if k[:2] == (world, start)]
        out.append({"world": world, "start": start, **_compare(keys, base, other, rng,
                                                               resamples)})
    if pooled and common:
        out.append({"world": POOLED, "start": None, **_compare(common, base, other, rng,
                                                               resamples)})
    return out


def comparison_markdown(rows: list[dict], name: str) -> str:
    """The table of :func:`paired_comparison` (``name``: the remedy's label)."""
    lines = [f"| world:start | baseline median [Q1, Q3] (capped) | {name} median [Q1, Q3] "
             "(capped) | difference of medians [95% paired bootstrap] | ratio of medians "
             "[95% paired bootstrap] |", "|---|---|---|---|---|"]
    for r in rows:
        pooled = r["world"] == POOLED
        cells = [f"{r[k][0]:.2f} [{r[k][1]:.2f}, {r[k][2]:.2f}] ({r['capped_' + k]}"
                 + (f" of {r['trials']})" if pooled else ")") for k in ("baseline", "remedy")]
        low, high = r["interval"]
        ratio_low, ratio_high = r["ratio_interval"]
        label = f"{POOLED}, starts 2-4" if pooled else f"{r['world']}:{r['start']}"
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | "
                     f"{r['difference']:+.2f} [{low:+.2f}, {high:+.2f}] | "
                     f"{r['ratio']:.2f} [{ratio_low:.2f}, {ratio_high:.2f}] |")
    return "\n".join(lines) + "\n"


@dataclass
class StoredSweep:
    """What ``pcnav compare`` reads of a results folder: every episode row, each
    trial's seed and each world's fingerprint."""

    folder: str
    rows: list[dict]
    seeds: dict[tuple[str, int, int], int]
    worlds: dict[str, str]


def stored_sweep(folder: str | Path) -> StoredSweep:
    """The episodes, seeds and worlds of ``folder/results.sqlite`` (of ``pcnav run``)."""
    path = Path(folder) / "results.sqlite"
    if not path.is_file():
        raise PcnavError(f"{folder}: no results.sqlite (run 'pcnav run' into it first)")
    with ResultStore.read(path) as store:
        return StoredSweep(str(folder), store.episode_rows(), store.trial_seeds(),
                           store.world_fingerprints())


def check_paired(baseline: StoredSweep, remedy: StoredSweep, budget: int) -> None:
    """Refuse two sweeps whose trials of ``budget`` are not the same trials: a world of
    one name but another layout, a trial of other seeds, an episode from another start."""
    both = f"{baseline.folder} and {remedy.folder}"
    for world in sorted(baseline.worlds.keys() & remedy.worlds.keys()):
        if baseline.worlds[world] != remedy.worlds[world]:
            raise PcnavError(f"{both}: world {world!r} differs (walls, starts or goal): "
                             "not the same trials")
    keys = sorted(k for k in baseline.seeds.keys() & remedy.seeds.keys() if k[1] == budget)
    for key in keys:
        if baseline.seeds[key] != remedy.seeds[key]:
            raise PcnavError(f"{both}: trial {key[2]} of {key[0]} has seed "
                             f"{baseline.seeds[key]} in one, {remedy.seeds[key]} in the other "
                             "(another protocol.seed?): not the same trials")
    starts = {(r["world"], r["budget"], r["trial"], r["episode"]): r["start"]
              for r in baseline.rows if r["budget"] == budget}
    for r in remedy.rows:
        key = (r["world"], r["budget"], r["trial"], r["episode"])
        if key in starts and starts[key] != r["start"]:
            raise PcnavError(f"{both}: episode {key[3]} of {key[0]} trial {key[2]} starts at "
                             f"start {starts[key]} in one, {r['start']} in the other: "
                             "not the same trials")


def compare_folders(baseline: str | Path, remedy: str | Path, budget: int, name: str, *,
                    seed: int = 0, resamples: int = 2000, out: str | Path | None = None) -> str:
    """The paired comparison of two results folders at ``budget`` as markdown (per world
    and start, then pooled); also written whole to ``out`` when given. Refuses two
    folders that are not of the same trials (:func:`check_paired`)."""
    base, other = stored_sweep(baseline), stored_sweep(remedy)
    check_paired(base, other, budget)
    rows = paired_comparison(base.rows, other.rows, budget, seed=seed, resamples=resamples,
                             pooled=True)
    if not rows:
        raise PcnavError(f"{baseline} and {remedy}: no episodes 2-4 of budget {budget} "
                         "stored in both")
    text = comparison_markdown(rows, name)
    if out is not None:
        with atomic_path(out) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return text
