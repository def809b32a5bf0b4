"""What pcnav ships beside its code: the experiment configs, the worlds and the robot.

They stay at the top of the repository (``experiments/``, ``worlds/``, ``robots/``) and
are installed with the package as ``pcnav.experiments``, ``pcnav.worlds`` and
``pcnav.robots``, read here through ``importlib.resources``: an editable install and a
wheel find the same files. A name that is not a file finds the bundled file of that
name: ``pcnav run table1`` runs ``experiments/table1.toml``, ``--world M104`` loads
``worlds/M104.toml``.
"""

from __future__ import annotations

import math
from functools import cache
from importlib.resources import files
from pathlib import Path
from xml.etree import ElementTree

from pcnav.errors import ConfigError, PcnavError

URDF_NAME = "pcnav_diffdrive.urdf"
WORLD_SUFFIXES = (".toml", ".xml")


def folder(kind: str) -> Path:
    """The installed folder of ``kind``: "experiments", "worlds" or "robots"."""
    try:
        return Path(str(files(f"pcnav.{kind}")))
    except ModuleNotFoundError:
        raise PcnavError(f"pcnav.{kind}: not installed (an installation older than the "
                         "bundled folders: reinstall pcnav, e.g. make .venv/.installed)") from None


def configs() -> dict[str, Path]:
    """The bundled experiment configs by name (the file's stem), in name order."""
    return {path.stem: path for path in sorted(folder("experiments").glob("*.toml"))}


def worlds() -> dict[str, Path]:
    """The bundled worlds by name (the path below ``worlds/`` without its suffix)."""
    root = folder("worlds")
    return {path.relative_to(root).with_suffix("").as_posix(): path
            for path in sorted(root.rglob("*")) if path.suffix in WORLD_SUFFIXES}


def _bundled(name: str, kind: str, found: dict[str, Path],
             suffixes: tuple[str, ...]) -> Path | None:
    """The bundled file ``name`` names: its name, with or without a suffix and with or
    without the folder it has in the repository (``experiments/table1.toml``), so that
    commands written at the repository's root run anywhere."""
    stem = name[:-len(Path(name).suffix)] if Path(name).suffix in suffixes else name
    return found.get(stem.removeprefix(f"{kind}/"))


def config_file(name: str | Path) -> Path:
    """``name`` if it is a file, else the bundled config of that name (``table1``,
    ``table1.toml``, ``experiments/table1.toml``); a name that is neither is returned as
    given, for the caller's "no such file"."""
    path = Path(name)
    if path.is_file():
        return path
    return _bundled(str(name), "experiments", configs(), (".toml",)) or path


def world_file(name: str | Path, beside: Path | None = None) -> Path:
    """The world file ``name`` names: ``beside / name`` (default: the working folder) if
    it is a file, else the bundled world of that name (``M104`` or ``M104.toml``); a
    name that is neither is returned as the path below ``beside``."""
    path = Path(name) if beside is None else beside / name
    if path.is_file():
        return path
    return _bundled(str(name), "worlds", worlds(), WORLD_SUFFIXES) or path


def first_comment(path: Path) -> str:
    """The text of the first comment line of a config or world file ('' if none)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return ""


def urdf_path() -> Path:
    """The robot's URDF, ``robots/pcnav_diffdrive.urdf``."""
    path = folder("robots") / URDF_NAME
    if not path.is_file():
        raise PcnavError(f"{path}: robot URDF not found (an incomplete pcnav installation: "
                         "reinstall it)")
    return path


@cache
def urdf_dimensions(path: Path | None = None) -> tuple[float, float, float]:
    """Wheel radius, axle length (distance between the wheel centres) and chassis radius
    (m) of the URDF at ``path`` (default: the robot's)."""
    robot = ElementTree.parse(path or urdf_path()).getroot()

    def collision_radius(link: str) -> float:
        return float(robot.find(f"link[@name={link!r}]/collision/geometry/*").get("radius"))

    def joint_xyz(joint: str) -> list[float]:
        return [float(v) for v in robot.find(f"joint[@name='{joint}']/origin").get("xyz").split()]

    axle = math.dist(joint_xyz("left_wheel_joint"), joint_xyz("right_wheel_joint"))
    return collision_radius("left_wheel"), axle, collision_radius("chassis")


@cache
def scanner_mount(path: Path | None = None) -> tuple[float, float, float]:
    """The scanner frame's position (x ahead, y left, z up; m) relative to the base frame
    (the axle centre, at axle height) in the URDF at ``path`` (default: the robot's):
    its ``<sensor name="scanner">`` element's origin."""
    robot = ElementTree.parse(path or urdf_path()).getroot()
    sensor = robot.find("sensor[@name='scanner']/origin")
    if sensor is None:
        raise ConfigError(f"{path or urdf_path()}: the robot has no <sensor name='scanner'> "
                          "frame, so robot.localization = 'scan_match' cannot scan")
    x, y, z = (float(v) for v in sensor.get("xyz").split())
    return x, y, z
