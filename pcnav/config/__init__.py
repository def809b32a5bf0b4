"""Typed configuration: the schema (every key, its default and meaning), its loading and
the rules between keys.

A config file is TOML, a table per section (``[learning]``, ...; a study's own section,
registered by the study with :func:`study_section`, for its command only). Every key is
optional; unknown keys, wrong types and values out of range are errors naming the file
and the key. Units: m, rad, actions, events.

- :mod:`pcnav.config.schema`: the sections and their keys (:func:`param`);
- :mod:`pcnav.config.loading`: :class:`Config`, TOML files, ``--set`` overrides, checks;
- :mod:`pcnav.config.rules`: the rules between keys, and :func:`footprint_of`;
- :mod:`pcnav.config.strategies`: the replay strategies and what each needs;
- :mod:`pcnav.config.bundled`: the configs, worlds and robot shipped with pcnav, the one
  way into the package's resources (the simulator reads the URDF through it).
"""

from pcnav.config.bundled import (
    config_file,
    scanner_mount,
    urdf_dimensions,
    urdf_path,
    world_file,
)
from pcnav.config.loading import (
    RULES,
    STUDY_SECTIONS,
    Config,
    check_rules,
    from_dict,
    load_config,
    parse_override,
    register_rules,
    section_from_dict,
    study_section,
)
from pcnav.config.rules import (
    broken_rules,
    cap_text,
    check_robot,
    episode_cap,
    footprint_of,
    footprint_sight,
    world_budget,
    world_patience,
)
from pcnav.config.schema import (
    PAPER_PLACE_CELLS,
    STEP_SLACK,
    DetoursConfig,
    LearningConfig,
    PlaceCellConfig,
    ProtocolConfig,
    ReplayConfig,
    ReplayStrategy,
    RobotConfig,
    ScanMatchConfig,
    ScannerConfig,
    WorldConfig,
    param,
)
from pcnav.config.strategies import STRATEGIES, Strategy

__all__ = ["PAPER_PLACE_CELLS", "RULES", "STEP_SLACK", "STRATEGIES", "STUDY_SECTIONS", "Config",
           "DetoursConfig", "LearningConfig", "PlaceCellConfig", "ProtocolConfig", "ReplayConfig",
           "ReplayStrategy", "RobotConfig", "ScanMatchConfig", "ScannerConfig", "Strategy",
           "WorldConfig", "broken_rules", "cap_text", "check_robot", "check_rules", "config_file",
           "episode_cap", "footprint_of", "footprint_sight", "from_dict", "load_config", "param",
           "parse_override", "register_rules", "scanner_mount", "section_from_dict",
           "study_section", "urdf_dimensions", "urdf_path", "world_budget", "world_file",
           "world_patience"]
