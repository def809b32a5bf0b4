"""mkdocs hooks (mkdocs.yml ``hooks:``): the generated pages of tools/docs_reference.py,
added to the site as it is built, and the version pcnav and the site share."""

from __future__ import annotations

import sys
from pathlib import Path

from mkdocs.structure.files import File

sys.path.insert(0, str(Path(__file__).resolve().parent))

import docs_reference  # noqa: E402  (tools/ is not a package)


def on_config(config, **kwargs):
    from pcnav import __version__

    config.extra["version"] = __version__
    config.site_name = f"{config.site_name} {__version__}"
    return config


def on_files(files, config, **kwargs):
    for path, page in docs_reference.PAGES.items():
        files.append(File.generated(config, path, content=page()))
    return files
