"""Robot descriptions by name from the ``example-robot-data`` package, or a user's URDF file.

Shared by every plugin that loads a URDF (the ``lerobot`` source's forward kinematics, the ``urdf_arms`` and
G1 targets). ``example-robot-data`` installs (through cmeel) ``<site-packages>/cmeel.prefix/share/example-robot-data/
robots/<name>_description/`` (``urdf/*.urdf``, or ``robots/*.urdf`` for kinova, tiago, solo, ...; ``talos_data`` for
Talos) with meshes beside them; it ships no Python loader in this version, so the lookup by name is written here:
``so_arm`` -> ``so_arm_description``, and the URDF file is the only one in that folder or the one named by
``urdf_file`` (the error lists them). Nothing here imports the package, so the core does not depend on it.
"""

from __future__ import annotations

import functools
import sys
import sysconfig
from pathlib import Path

SHARE = Path("cmeel.prefix/share/example-robot-data")
PACKAGE_URI = "package://example-robot-data/"


@functools.cache
def share_dir() -> Path:
    """The installed ``example-robot-data`` share folder (holds ``robots/``).

    Raises:
        FileNotFoundError: the package is not installed in this environment.
    """
    roots = [Path(sysconfig.get_paths()[k]) for k in ("purelib", "platlib")] + [Path(p) for p in sys.path if p]
    for root in roots:
        if (root / SHARE / "robots").is_dir():
            return root / SHARE
    raise FileNotFoundError(f"{SHARE}/robots not found in site-packages; install the 'example-robot-data' package")


def _folder(name: str) -> Path | None:
    robots = share_dir() / "robots"
    for suffix in ("_description", "_data"):
        if (robots / f"{name}{suffix}").is_dir():
            return robots / f"{name}{suffix}"
    return None


def _urdfs(folder: Path) -> dict[str, Path]:
    return {p.name: p for p in sorted(folder.rglob("*.urdf"))}


def robot_names() -> list[str]:
    """Names accepted by :func:`robot_urdf` (the ``<name>_description`` / ``<name>_data`` folders with URDFs)."""
    robots = share_dir() / "robots"
    return sorted(p.name.removesuffix("_description").removesuffix("_data") for p in robots.iterdir()
                  if p.is_dir() and _urdfs(p))


def robot_urdf(name: str, urdf_file: str | None = None) -> Path:
    """The URDF of example-robot-data robot ``name`` (e.g. ``"so_arm"``, ``"panda"``, ``"ur"``, ``"kinova"``).

    Args:
        name: Robot name, the description folder without ``_description``.
        urdf_file: File name of the URDF; needed when the folder holds several (``so101.urdf``, ``ur5_robot.urdf``).

    Raises:
        ValueError: unknown robot or ambiguous / unknown file; the message lists the valid choices.
    """
    folder = _folder(name)
    if folder is None:
        raise ValueError(f"unknown example-robot-data robot {name!r}; robots are {robot_names()}")
    files = _urdfs(folder)
    if urdf_file is None:
        if len(files) != 1:
            raise ValueError(f"robot {name!r} has several URDF files, set urdf_file to one of {sorted(files)}")
        urdf_file = next(iter(files))
    if urdf_file not in files:
        raise ValueError(f"robot {name!r} has no URDF {urdf_file!r}; files are {sorted(files)}")
    return files[urdf_file]


def urdf_path(urdf: str | Path | None, robot: str | None, urdf_file: str | None = None) -> Path:
    """A config's URDF: the user's file ``urdf`` when given, else example-robot-data robot ``robot``.

    Raises:
        ValueError: a missing user URDF, or an unknown robot or file (:func:`robot_urdf`).
    """
    if urdf is not None:
        if not Path(urdf).is_file():
            raise ValueError(f"URDF {urdf} does not exist")
        return Path(urdf)
    return robot_urdf(robot, urdf_file)


def resolved_urdf_text(path: Path) -> str:
    """URDF text with ``package://example-robot-data/`` mesh URIs turned into absolute paths."""
    text = Path(path).read_text()
    if PACKAGE_URI in text:
        text = text.replace(PACKAGE_URI, str(share_dir()) + "/")
    return text
