"""mkdocs hooks (mkdocs.yml ``hooks:``): the generated pages of tools/docs_reference.py,
added to the site as it is built, and the version pcnav and the site share."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from mkdocs.structure.files import File

sys.path.insert(0, str(Path(__file__).resolve().parent))

import docs_reference  # noqa: E402  (tools/ is not a package)

log = logging.getLogger("mkdocs.hooks.pcnav")


PENDING = {"localization.md"}
"""Pages another piece of work is writing: in the nav once they exist, left out (and said
so) until then. Every other page the nav names must exist, or the strict build fails."""


def _prune(nav, missing):
    out = []
    for item in nav:
        if isinstance(item, dict):
            (title, value), = item.items()
            if isinstance(value, list):
                out.append({title: _prune(value, missing)})
            elif value not in missing:
                out.append(item)
        elif item not in missing:
            out.append(item)
    return out


def on_config(config, **kwargs):
    from pcnav import __version__

    config.extra["version"] = __version__
    config.site_name = f"{config.site_name} {__version__}"
    missing = {p for p in PENDING if not (Path(config.docs_dir) / p).exists()}
    if missing:
        log.info("not yet written, left out of the nav: %s", ", ".join(sorted(missing)))
        config.nav = _prune(config.nav, missing)
    return config


def on_files(files, config, **kwargs):
    for path, page in docs_reference.PAGES.items():
        files.append(File.generated(config, path, content=page()))
    return files
