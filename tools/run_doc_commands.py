"""Run the commands and code of the tutorial and of every how-to guide, as a reader would.

Usage: python tools/run_doc_commands.py [--list] [PAGE.md ...]

Every ``sh`` block of docs/tutorial.md and docs/howto/*.md (in that order, or the pages
named) runs in bash with ``set -e``, and every ``python`` block with this interpreter,
all in one fresh temporary folder, so that a later page reads what an earlier one wrote
(the tutorial's results/table1). Nothing is written into the repository. As the pages say:

- a ``pcnav run``, ``noise-sweep`` or ``budget-curve`` without ``--trials`` gets
  ``--trials 1`` (the tutorial's full Table I, 50 trials, runs as 1);
- lines that cannot run here are left out: ``make`` and ``git`` (the Makefile's own
  targets, which CI runs itself), ``cd``, ``pip`` installs (CI installs the extras first),
  a cluster's processes (``dask ...``, ``--scheduler``), and usage lines with
  placeholders (``[--out DIR]``, ``CONFIG``, ``path/to/``);
- a block right after ``<!-- not run: ... -->`` is an illustration, not a program.

Exit status 1 at the first block that fails, with its page, line and output.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = re.compile(r"^(make|git|cd|dask) |pip install|--scheduler|path/to/|\[--|\bCONFIG\b|"
                  r"\bDIR\b|\.\.\.")
TRIALS = re.compile(r"^pcnav (run|noise-sweep|budget-curve) ")


def pages(named: list[str]) -> list[Path]:
    if named:
        return [Path(p).resolve() for p in named]
    return [ROOT / "docs/tutorial.md", *sorted((ROOT / "docs/howto").glob("*.md"))]


def blocks(page: Path):
    """(line number, language, code) of every block of ``page`` that is to run."""
    text = page.read_text(encoding="utf-8")
    pattern = r"(<!-- not run:[^>]*-->\s*\n)?^( *)```(sh|python)\n(.*?)^\2```"
    for m in re.finditer(pattern, text, flags=re.M | re.S):
        if m.group(1):
            continue
        indent = len(m.group(2))
        code = "\n".join(line[indent:] for line in m.group(4).splitlines())
        yield text[:m.start(2)].count("\n") + 1, m.group(3), code


def shell_script(code: str) -> str:
    """The block's lines that run here, each pcnav run given --trials 1 if it has none."""
    lines, heredoc = [], None
    for line in code.replace("\\\n", " ").splitlines():
        if heredoc is not None:
            lines.append(line)
            heredoc = None if line.strip() == heredoc else heredoc
            continue
        start = re.search(r"<<'?(\w+)'?", line)
        if start:
            heredoc = start.group(1)
        command = line.split("  #")[0].strip()
        if not command or command.startswith("#") or SKIP.search(command) \
                or command.endswith("&"):
            continue
        if TRIALS.match(command) and "--trials" not in command:
            command += " --trials 1"
        lines.append(command)
    return "\n".join(["set -euo pipefail", *lines])


def main(argv: list[str]) -> int:
    listing = "--list" in argv
    todo = [(page, *b) for page in pages([a for a in argv if a != "--list"])
            for b in blocks(page)]
    if listing:
        for page, line, lang, code in todo:
            body = shell_script(code) if lang == "sh" else code
            print(f"--- {page.relative_to(ROOT)}:{line} ({lang})\n{body}")
        return 0
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory(prefix="pcnav-doc-commands-") as where:
        for page, line, lang, code in todo:
            name = f"{page.relative_to(ROOT)}:{line}"
            argv = (["bash", "-c", shell_script(code)] if lang == "sh"
                    else [sys.executable, "-c", code])
            print(f"{name}: {lang}", flush=True)
            done = subprocess.run(argv, cwd=where, env=env, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"{name}: failed (exit {done.returncode})\n{done.stdout}{done.stderr}")
                return 1
    print(f"{len(todo)} blocks of {len({p for p, *_ in todo})} pages ran")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
