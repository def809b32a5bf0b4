"""The replay strategies (``[replay] strategy``), each declared once, here: its name, what
it does and what it needs. The config accepts these names, the rules and the trial read
the needs, and pcnav.core.strategies runs each one.

A new strategy: its declaration below, and its run in pcnav.core.strategies (``RUNS``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Strategy:
    """What a replay strategy is and needs.

    buffer: the trial keeps its online transitions for it (an ExperienceBuffer of
    ``replay.buffer_size``); matrix_rule: the path matrix's learning rule
    (pcnav.core.path_matrix: 'johnson-redish' also drops the obstacle inhibitor);
    bound_rules: the ``replay.bound_rule`` values it applies (its kernel's);
    follows_policy: it can draw by the actor's preferences (``replay.follow_policy``).
    """

    name: str
    doc: str
    buffer: bool = False
    matrix_rule: Literal["paper", "johnson-redish"] = "paper"
    bound_rules: tuple[str, ...] = ("clip", "shift")
    follows_policy: bool = False


STRATEGIES = {s.name: s for s in (
    Strategy("path-matrix", "the paper: softmax over c_ij", follows_policy=True),
    Strategy("none", ""),
    Strategy("max-connection", "always the strongest c_ij"),
    Strategy("johnson-redish", "path matrix learned with P'_i(t+1), no inhibitor",
             matrix_rule="johnson-redish", follows_policy=True),
    Strategy("experience", "online transitions drawn uniformly from a buffer", buffer=True,
             bound_rules=("clip",)),
    Strategy("prioritized", "prioritised sweeping over the path matrix's pairs, largest "
             "|delta| first", bound_rules=("clip",)),
    Strategy("reverse", "the paper's draws run backward, from a cell to one of its "
             "predecessors"),
)}
"""Every replay strategy by name, in the order of the config's documentation."""

STRATEGIES_DOC = ", ".join(f"'{s.name}'" + (f" ({s.doc})" if s.doc else "")
                           for s in STRATEGIES.values())
"""The strategies as ``replay.strategy``'s documentation lists them."""
