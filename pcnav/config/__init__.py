"""Typed configuration: the schema (every key, its default and meaning) and its loading.

A config file is TOML, a table per section (``[learning]``, ...; a study's own section of
:data:`STUDY_SECTIONS` for its command only). Every key is optional; unknown keys, wrong
types and values out of range are errors naming the file and the key. Units: m, rad,
actions, events.
"""

from pcnav.config.loading import (
    Config,
    from_dict,
    load_config,
    parse_override,
    section_from_dict,
)
from pcnav.config.schema import (
    STUDY_SECTIONS,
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

__all__ = ["STUDY_SECTIONS", "Config", "DetoursConfig", "LearningConfig", "PlaceCellConfig",
           "ProtocolConfig", "ReplayConfig", "ReplayStrategy", "RobotConfig", "ScanMatchConfig",
           "ScannerConfig", "WorldConfig", "from_dict", "load_config", "param",
           "parse_override", "section_from_dict"]
