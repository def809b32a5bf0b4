"""No module of pcnav past 400 lines: a lint (``make lint``; tests/test_layers.py runs it).

``python tools/line_limit.py [FOLDER]`` prints ``path: N lines`` for every module of
FOLDER (default: the package beside this script) longer than the limit, and exits 1 if
there is one.
"""

from __future__ import annotations

import sys
from pathlib import Path

MAX_LINES = 400


def too_long(folder: Path, limit: int = MAX_LINES) -> list[str]:
    """``path: N lines`` of every ``*.py`` below ``folder`` with more than ``limit`` lines."""
    found = []
    for path in sorted(folder.rglob("*.py")):
        lines = path.read_text(encoding="utf-8").count("\n")
        if lines > limit:
            found.append(f"{path}: {lines} lines (at most {limit})")
    return found


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / "pcnav"
    found = too_long(folder)
    print("\n".join(found) or f"{folder}: no module over {MAX_LINES} lines")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
