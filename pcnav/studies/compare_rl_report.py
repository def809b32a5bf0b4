"""The table and figure of ``pcnav compare-rl`` (pcnav.studies.compare_rl), from what is
stored in its results folder (pcnav's sweep in ``OUT/pcnav/``, the units in
``OUT/units.sqlite``): the rows, markdown and panels of its study contract.

- ``compare_rl.csv`` / ``compare_rl.md``: per maze (one markdown table each), start k and
  protocol: the extra step ratio from start k (pcnav: median [Q1, Q3] of episode k over
  trials; PPO: of the per-seed median over its scored episodes, over seeds; protocol (b):
  at its last evaluation), the online env steps before it (median), protocol (b)'s env
  steps to a median <= 1.0 and <= 0.5 (median over seeds, a seed that never got there
  counted as beyond ``rl.steps``), and the compute: replay events or gradient steps and
  CPU-seconds (pcnav: replay + online before episode k; PPO: all its training, of which
  the environment's steps; scoring not counted);
- ``compare_rl.png``: extra step ratio against online env steps (log-log), one panel per
  maze: PPO's random-start runs (scored from starts 2-4 pooled; median and IQR band over
  seeds; a seed stopped early keeps its last value) and fixed-start runs (over seeds and
  starts), PPO's same-experience scores, pcnav's episodes 2-4 and their medians.
"""

from __future__ import annotations

import numpy as np

from pcnav.experiment.store import ResultStore
from pcnav.experiment.units import UNITS_FILE, UnitResult, UnitStore
from pcnav.report.plots import label_log_ratio_axis, new_axes
from pcnav.report.tables import format_budget, group_rows, quartiles
from pcnav.studies.compare_rl_units import CRITERIA, IDENTITY_DEFAULTS, PROTOCOLS, identity
from pcnav.studies.contract import StudyFolder

COLUMNS = ("maze", "start", "protocol", "n", "ratio_median", "ratio_q1", "ratio_q3",
           "env_steps", "steps_to_1", "reached_1", "steps_to_0.5", "reached_0.5",
           "replay_events", "gradient_steps", "cpu_s", "cpu_replay_s", "cpu_online_s",
           "cpu_env_s")

FLOOR = 0.02
"""The figure's lowest extra step ratio (a log axis has no 0)."""


def _median(values) -> float | None:
    values = list(values)
    return float(np.median(values)) if values else None


def _row(maze: str, start: int, protocol: str, ratios: list[float], **values) -> dict:
    q1, median, q3 = quartiles(ratios)
    row = dict.fromkeys(COLUMNS)
    row.update(maze=maze, start=start, protocol=protocol, n=len(ratios), ratio_median=median,
               ratio_q1=q1, ratio_q3=q3, **values)
    return row


def pcnav_rows(maze: str, episodes: list[dict], cpu: list[dict], budget: int) -> list[dict]:
    """Episode k of pcnav's trials, with their online steps, replay events and CPU time
    before it (``cpu``: the stored reruns of its trials, perhaps not all yet)."""
    by_trial = group_rows(episodes, lambda e: e["trial"])
    rows = []
    for k in range(2, 1 + max(e["episode"] for e in episodes)):
        before = [sum(e["actions"] for e in trial if e["episode"] < k)
                  for trial in by_trial.values()]
        rows.append(_row(
            maze, k, "pcnav", [e["extra_step_ratio"] for e in episodes if e["episode"] == k],
            env_steps=_median(before),
            replay_events=(k - 1) * budget,
            cpu_replay_s=_median(sum(c["replay_cpu"][:k - 1]) for c in cpu),
            cpu_online_s=_median(sum(c["online_cpu"][:k - 1]) for c in cpu),
            cpu_s=_median(sum(c["replay_cpu"][:k - 1]) + sum(c["online_cpu"][:k - 1])
                          for c in cpu)))
    return rows


def same_experience_row(maze: str, start: int, results: list[dict]) -> dict:
    return _row(maze, start, "same-experience",
                [float(np.median(r["ratios"])) for r in results],
                env_steps=_median(r["env_steps"] for r in results),
                gradient_steps=_median(r["gradient_steps"] for r in results),
                cpu_s=_median(r["learn_cpu"] for r in results),
                cpu_env_s=_median(r["env_cpu"] for r in results))


def first_within(curve: list[dict], start: int, threshold: float) -> dict | None:
    """The first evaluation whose median from ``start`` is <= threshold (None: none)."""
    return next((p for p in curve if np.median(p["ratios"][str(start)]) <= threshold), None)


def criterion_row(maze: str, start: int, protocol: str, curves: list[list[dict]],
                  steps: int) -> dict:
    """Protocol (b) from ``start``: the last evaluation's ratio and the steps to each
    criterion (never reached: beyond ``steps``, shown as 'not within S')."""
    values = {}
    for threshold, key in zip(CRITERIA, ("1", "0.5"), strict=True):
        hits = [first_within(c, start, threshold) for c in curves]
        to = [h["env_steps"] if h else np.inf for h in hits]
        median = float(np.median(to))
        values[f"steps_to_{key}"] = None if np.isinf(median) else median
        values[f"reached_{key}"] = sum(h is not None for h in hits)
    reached = [first_within(c, start, CRITERIA[-1]) or c[-1] for c in curves]
    values.update(env_steps=_median(r["env_steps"] for r in reached),
                  gradient_steps=_median(r["gradient_steps"] for r in reached),
                  cpu_s=_median(r["learn_cpu"] for r in reached),
                  cpu_env_s=_median(r["env_cpu"] for r in reached))
    return _row(maze, start, protocol, [float(np.median(c[-1]["ratios"][str(start)]))
                                        for c in curves], **values)


def stored_units(folder: StudyFolder) -> list[UnitResult]:
    """Every unit stored in the folder (none yet: []); units of another config or [rl]
    section are refused."""
    database = folder.path / UNITS_FILE
    if not database.is_file():
        return []
    with UnitStore.read(database, identity(folder.cfg, folder.section),
                        IDENTITY_DEFAULTS) as store:
        return store.results()


def pcnav_episodes(folder: StudyFolder) -> list[dict]:
    """The episode rows of pcnav's sweep stored in the folder (none yet: [])."""
    database = folder.path / "pcnav" / "results.sqlite"
    if not database.is_file():
        return []
    with ResultStore.read(database) as store:
        return store.episode_rows()


def compare_rows(folder: StudyFolder) -> list[dict]:
    """The table's rows of every maze stored in the folder."""
    rl = folder.section
    by_group = group_rows(stored_units(folder), lambda u: (u.unit["maze"], u.unit["protocol"]))
    rows = []
    for maze, group in group_rows(pcnav_episodes(folder), lambda e: e["world"]).items():
        cpu = [u.result for u in by_group.get((maze, "pcnav"), [])]
        rows += pcnav_rows(maze, group, cpu, folder.cfg.protocol.budgets[0])
    for (maze, protocol), group in by_group.items():
        by_start = group_rows(group, lambda u: u.unit["start"])
        if protocol == "same-experience":
            rows += [same_experience_row(maze, k, [u.result for u in us])
                     for k, us in by_start.items()]
        elif protocol == "random-start":
            curves = [u.result["curve"] for u in group]
            rows += [criterion_row(maze, int(k), protocol, curves, rl.steps)
                     for k in curves[0][0]["ratios"]]
        elif protocol == "fixed-start":
            rows += [criterion_row(maze, k, protocol, [u.result["curve"] for u in us],
                                   rl.steps) for k, us in by_start.items()]
    return sorted(rows, key=lambda r: (r["maze"], r["start"], PROTOCOLS.index(r["protocol"])))


def _steps(value: float | None, reached: int | None, n: int, steps: int) -> str:
    if value is None:
        return f"not within {steps:,}" + (f" ({reached}/{n})" if reached else "")
    return f"{value:,.0f}" + (f" ({reached}/{n})" if reached < n else "")


def compare_markdown(rows: list[dict], folder: StudyFolder) -> str:
    cfg, rl = folder.cfg, folder.section
    budget = format_budget(cfg.protocol.budgets[0])
    lines = [f"Extra step ratio from start k, median [Q1, Q3]: pcnav over "
             f"{cfg.protocol.trials} trials (episode k, RB = {budget}), PPO over {rl.seeds} "
             f"seeds (each seed's median over {rl.eval_episodes} scored episodes). Env steps: "
             f"online steps before the score (protocol (b): to the <= 0.5 evaluation, else "
             f"the last); steps to <= x: median over seeds ((reached/seeds) when not all); "
             f"CPU-s: median per trial or seed, PPO's env steps' share in brackets.", ""]
    for maze in dict.fromkeys(r["maze"] for r in rows):
        lines += [f"**{maze}**", "", "| start | learner | extra step ratio | env steps "
                  "| steps to <= 1.0 | steps to <= 0.5 | compute | CPU-s |", "|---" * 8 + "|"]
        for r in (r for r in rows if r["maze"] == maze):
            ratio = f"{r['ratio_median']:.2f} [{r['ratio_q1']:.2f}, {r['ratio_q3']:.2f}]"
            to = ["-", "-"]
            if r["protocol"] == "pcnav":
                compute = f"{format_budget(r['replay_events'])} replay events"
                cpu = "-" if r["cpu_s"] is None else \
                    f"{r['cpu_s']:.2f} ({r['cpu_replay_s']:.2f} replay)"
            else:
                compute = f"{r['gradient_steps']:,.0f} gradient steps"
                cpu = f"{r['cpu_s']:.1f} ({r['cpu_env_s']:.1f} env)"
                if r["protocol"] != "same-experience":
                    to = [_steps(r[f"steps_to_{x}"], r[f"reached_{x}"], r["n"], rl.steps)
                          for x in ("1", "0.5")]
            learner = "pcnav" if r["protocol"] == "pcnav" else f"PPO {r['protocol']}"
            lines.append(f"| {r['start']} | {learner} | {ratio} | {r['env_steps']:,.0f} "
                         f"| {to[0]} | {to[1]} | {compute} | {cpu} |")
        lines.append("")
    return "\n".join(lines)


def pooled_curve(curves: list[list[dict]]) -> tuple[np.ndarray, np.ndarray]:
    """(env steps, (seeds, points) median ratios pooled over the scored starts), each
    seed's last value carried on after it stopped."""
    longest = max(curves, key=len)
    x = np.array([p["env_steps"] for p in longest], dtype=float)
    y = np.array([[np.median(np.concatenate(list(c[min(i, len(c) - 1)]["ratios"].values())))
                   for i in range(len(x))] for c in curves])
    return x, y


def plot_compare_rl(rows: list[dict], maze: str, folder: StudyFolder, fig=None, ax=None):
    """One maze's panel: extra step ratio against online env steps (log-log)."""
    from matplotlib import ticker

    fig, ax = new_axes(fig, ax, size=(4.6, 4.4))
    mine = [u for u in stored_units(folder) if u.unit["maze"] == maze]
    for protocol, color, label in (
            ("random-start", "C0", "PPO, random starts, scored from 2-4 (median, IQR)"),
            ("fixed-start", "C1", "PPO, trained and scored from start {} (median, IQR)")):
        runs = [u for u in mine if u.unit["protocol"] == protocol]
        curves = [u.result["curve"] for u in runs]
        if curves:
            label = label.format("/".join(sorted({str(u.unit["start"]) for u in runs})))
            x, y = pooled_curve(curves)
            q1, med, q3 = np.maximum(np.percentile(y, [25, 50, 75], axis=0), FLOOR)
            ax.plot(x, med, "-", color=color, label=label)
            ax.fill_between(x, q1, q3, color=color, alpha=0.2, linewidth=0)
    same = [u for u in mine if u.unit["protocol"] == "same-experience"]
    for k, marker in zip((2, 3, 4), "^sD", strict=False):
        pts = [(u.result["env_steps"], np.median(u.result["ratios"]))
               for u in same if u.unit["start"] == k]
        if pts:
            px, py = np.array(pts).T
            ax.scatter(px, np.maximum(py, FLOOR), marker=marker, s=22, color="C3",
                       alpha=0.7, label=f"PPO, same experience, start {k}")
    episodes = [e for e in pcnav_episodes(folder) if e["world"] == maze]
    trials = group_rows(episodes, lambda e: e["trial"])
    for k, marker in zip((2, 3, 4), "^sD", strict=False):
        pts = [(sum(e["actions"] for e in t if e["episode"] < k),
                next(e["extra_step_ratio"] for e in t if e["episode"] == k))
               for t in trials.values() if len(t) >= k]
        if pts:
            px, py = np.array(pts, dtype=float).T
            ax.scatter(px, np.maximum(py, FLOOR), marker=marker, s=12, color="C2",
                       alpha=0.35, linewidth=0,
                       label="pcnav, one trial's episode k (light)" if k == 2 else None)
            ax.scatter([np.median(px)], [max(np.median(py), FLOOR)], marker=marker, s=70,
                       color="C2", edgecolor="black", label=f"pcnav, start {k} (median)")
    for level in CRITERIA:
        ax.axhline(level, color="0.6", linewidth=0.8, linestyle="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    label_log_ratio_axis(ax.yaxis)
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: _steps_label(v)))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    ax.set_title(maze)
    ax.set_xlabel("online env steps before the score (log)")
    spec = ax.get_subplotspec()
    if spec is None or spec.is_first_col():
        ax.set_ylabel("extra step ratio from start k (log)")
    ax.grid(True, which="major", color="0.92")
    ax.tick_params(labelleft=True)
    return fig, ax


def _steps_label(value: float) -> str:
    """1000 -> '1k', 100000 -> '100k'."""
    return f"{value / 1000:g}k" if value >= 1000 else f"{value:g}"
