"""A whole configuration (:class:`Config`) and its loading: TOML files, ``--set``
overrides and their checks.

Every key is optional; unknown keys, wrong types and values out of range are errors
naming the file and the key; then the rules between keys are checked (:data:`RULES`:
pcnav.config.rules registers them). A study's own section (:data:`STUDY_SECTIONS`) is read
by the study's command only: the study registers it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import reprlib
import typing
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pcnav.config.bundled import config_file, world_file
from pcnav.config.schema import (
    DetoursConfig,
    LearningConfig,
    PlaceCellConfig,
    ProtocolConfig,
    ReplayConfig,
    RobotConfig,
    ScanMatchConfig,
    ScannerConfig,
    WorldConfig,
)
from pcnav.errors import ConfigError
from pcnav.files import tomllib

STUDY_SECTIONS: dict[str, str] = {}
"""A study's own section -> the command that reads and checks it (:func:`study_section`)."""

STUDY_TYPES: dict[str, type] = {}
"""A study's own section -> its dataclass (:func:`study_section`, :func:`load_study_config`)."""

RULES: list[Callable[[Config], Iterable[tuple[tuple[str, ...], str]]]] = []
"""The rules between keys, in the order they are checked: each yields (keys, reason) of
every rule a config breaks, keys as ``section.key`` (:func:`register_rules`)."""


def study_section(name: str, command: str) -> Callable[[type], type]:
    """Class decorator of a study's section ``[name]``, read and checked by ``command``
    only: every other command refuses a config that has it, naming ``command``."""
    def register(cls: type) -> type:
        STUDY_SECTIONS[name], STUDY_TYPES[name] = command, cls
        return cls
    return register


def register_rules(check: Callable[[Config], Iterable[tuple[tuple[str, ...], str]]]):
    """Decorator: check ``check``'s rules whenever a config is built (:data:`RULES`)."""
    RULES.append(check)
    return check


@dataclass(frozen=True)
class Config:
    """A whole experiment."""

    world: WorldConfig = field(default_factory=WorldConfig)
    place_cells: PlaceCellConfig = field(default_factory=PlaceCellConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    scanner: ScannerConfig = field(default_factory=ScannerConfig)
    scan_match: ScanMatchConfig = field(default_factory=ScanMatchConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    detours: DetoursConfig = field(default_factory=DetoursConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready nested dict (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def replace(self, section: str, **values: Any) -> Config:
        """A copy with some keys of one section changed (checked like a file)."""
        data = self.to_dict()
        data[section].update(values)
        return from_dict(data, "<replace>")


def _coerce(value: Any, hint: Any, where: str) -> Any:
    """Check ``value`` against the type ``hint``; return it in canonical form."""
    origin = typing.get_origin(hint)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(map(repr, choices))}, "
                              f"not {reprlib.repr(value)}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: must be a list, not {type(value).__name__}")
        args = typing.get_args(hint)
        if origin is list:
            return [_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value)]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: must have {len(args)} items, not {len(value)}")
        pairs = enumerate(zip(value, args, strict=True))
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in pairs)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: must be true or false, not {reprlib.repr(value)}")
        return value
    if hint is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)  # lets budgets be written 16e6
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: must be an integer, not {reprlib.repr(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: must be a number, not {reprlib.repr(value)}")
        if isinstance(value, int) and value.bit_length() > 1024 or not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, not {reprlib.repr(value)}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: must be a string, not {reprlib.repr(value)}")
        return value
    raise TypeError(f"unsupported config type {hint!r} at {where}")  # a bug, not bad input


def _check_bounds(value: Any, meta: typing.Mapping[str, Any], where: str) -> None:
    """Every number in ``value`` (a list's and a nested list's too) within the bounds."""
    lo, hi = meta.get("min"), meta.get("max")
    for v in value if isinstance(value, list | tuple) else (value,):
        if isinstance(v, list | tuple):
            _check_bounds(v, meta, where)
        elif isinstance(v, int | float) and not isinstance(v, bool):
            if lo is not None and v < lo:
                raise ConfigError(f"{where}: must be >= {lo}, not {reprlib.repr(v)}")
            if hi is not None and v > hi:
                raise ConfigError(f"{where}: must be <= {hi}, not {reprlib.repr(v)}")


def section_from_dict(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: must be a table, not {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(fields)})")
    values = {}
    for name, value in data.items():
        key = f"{where}.{name}"
        values[name] = _coerce(value, hints[name], key)
        _check_bounds(values[name], fields[name].metadata, key)
    return cls(**values)


def from_dict(data: dict[str, Any], source: str = "<config>",
              origins: typing.Mapping[str, str] | None = None, study: str | None = None) -> Config:
    """Build a Config from nested dicts and check the rules between its keys (RULES);
    errors are prefixed by ``source`` and by the ``origins`` (``section.key`` -> the
    command-line text that set it) of the keys they name. study: the STUDY_SECTIONS section
    the caller reads itself (skipped; any other is an error)."""
    sections = {f.name: f for f in dataclasses.fields(Config)}
    unknown = sorted(set(data) - set(sections) - {study})
    if unknown:
        reader = STUDY_SECTIONS.get(unknown[0])
        raise ConfigError(f"{source}: " + (f"[{unknown[0]}] is read by {reader} only" if reader
                          else f"unknown section [{unknown[0]}] (known: {', '.join(sections)})"))
    hints, built = typing.get_type_hints(Config), {}
    for name, value in ((k, v) for k, v in data.items() if k != study):
        try:
            built[name] = section_from_dict(hints[name], value, name)
        except ConfigError as err:
            raise ConfigError(f"{source}: {err}") from None
    check_rules(cfg := Config(**built), source, origins or {})
    return cfg


def check_rules(cfg: Config, source: str, origins: typing.Mapping[str, str]) -> None:
    """Raise a one-line ConfigError for the first rule ``cfg`` breaks, naming ``source``
    (the file), the command-line overrides of its keys (``origins``: ``section.key`` ->
    e.g. ``--set robot.step=0.3``) and the keys."""
    for keys, reason in (broken for check in RULES for broken in check(cfg)):
        given = list(dict.fromkeys(origins[k] for k in keys if k in origins))
        where = f"{source} with {' '.join(given)}" if given else source
        raise ConfigError(f"{where}: {', '.join(keys)}: {reason}")


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value as a TOML literal, else a bare string)."""
    key, sep, raw = text.partition("=")
    section, dot, name = key.strip().partition(".")
    if not sep or not dot or not section or not name:
        raise ConfigError(f"--set {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):  # not TOML, or nested too deeply
        value = raw.strip()
    return section, name, value


def load_config(path: str | Path | None, overrides: typing.Iterable[str | tuple] = (),
                study: str | None = None) -> Config:
    """Read a TOML experiment config (None: all defaults) and apply ``overrides`` in order:
    ``--set`` texts ``section.key=value``, or (section, key, value[, flag]) tuples of values
    a command line flag has already parsed (flag: e.g. ``--motion dynamic``, named by
    errors), checked like values in the file. study: as in from_dict.

    ``path`` may name a bundled config (``table1``, pcnav.config.bundled). Relative world paths
    in ``[protocol].worlds`` are resolved against the config file's folder, so a config
    runs the same from any working directory; a name that is no file there is a bundled
    world's (``M104``).
    """
    return from_dict(*_read(path, overrides), study)


def load_study_config(path: str | Path | None, overrides: typing.Iterable[str | tuple] = (),
                      study: str = "") -> tuple[Config, Any]:
    """A study's config from one reading of its file: the experiment config (as
    :func:`load_config`) and the study's own section ``[study]`` (the dataclass
    :func:`study_section` registered; its defaults where the file has none), each checked
    like any section; ``overrides`` may set keys of either."""
    data, source, origins = _read(path, overrides)
    cfg = from_dict(data, source, origins, study)
    try:
        section = section_from_dict(STUDY_TYPES[study], data.get(study, {}), study)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    return cfg, section


def _read(path: str | Path | None, overrides: typing.Iterable[str | tuple]
          ) -> tuple[dict[str, Any], str, dict[str, str]]:
    """(data, source, origins) of a config file read once and its overrides applied
    (:func:`load_config`), for :func:`from_dict`."""
    data: dict[str, Any] = {}
    source = "<defaults>"
    origins: dict[str, str] = {}
    if path is not None:
        path = config_file(path)
        source = str(path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such file, nor a bundled config (pcnav list)") from None
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"{path}: cannot read ({err})") from None
        except (tomllib.TOMLDecodeError, RecursionError) as err:  # (too deeply nested)
            raise ConfigError(f"{path}: not valid TOML ({err})") from None
        worlds = data.get("protocol", {}).get("worlds") if isinstance(
            data.get("protocol"), dict) else None
        if isinstance(worlds, list):
            data["protocol"]["worlds"] = [
                str(world_file(w, path.parent).resolve()) if isinstance(w, str) else w
                for w in worlds]
    for override in overrides:
        if isinstance(override, str):
            section, name, value = parse_override(override)
            origins[f"{section}.{name}"] = f"--set {override}"
        else:
            section, name, value, *flag = override
            origins[f"{section}.{name}"] = flag[0] if flag else f"{section}.{name} of a flag"
        if not isinstance(data.setdefault(section, {}), dict):
            raise ConfigError(f"--set {section}.{name}: [{section}] is not a table")
        data[section][name] = value
    return data, source, origins

