"""Locating the URDF files of the ``example-robot-data`` package.

``example-robot-data`` (installed from PyPI as a cmeel wheel) has no Python module: its files live
under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots/<package>/...``. This module
finds that directory and names each URDF by its file stem::

    >>> from twolink_pin.model.example_robots import example_robot_urdf
    >>> path = example_robot_urdf("double_pendulum_simple")  # doctest: +SKIP

Stems shared by two packages (``anymal``) are named ``<package>/<stem>``.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

from twolink_pin.exceptions import ModelError

_RELATIVE = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"

#: Fixed-base arms with revolute (or continuous) joints, and the joints to lock for each.
FIXED_BASE_ARMS: dict[str, tuple[str, ...]] = {
    "double_pendulum_simple": (),
    "double_pendulum": (),
    "double_pendulum_continuous": (),
    "ur3_robot": (),
    "ur5_robot": (),
    "ur10_robot": (),
    "z1": (),
    "xarm7": (),
    "so100": (),
    "so101": (),
    "kinova": (),
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
}


@functools.lru_cache(maxsize=1)
def robots_dir() -> Path | None:
    """The ``example-robot-data`` robots directory, or ``None`` if the package is not installed.

    Looks in ``$EXAMPLE_ROBOT_DATA_DIR`` first, then under every ``sys.path`` entry and
    ``sys.prefix``.
    """
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates = [Path(env)] if env else []
    candidates += [Path(p) / _RELATIVE for p in sys.path if p]
    candidates.append(Path(sys.prefix) / "share" / "example-robot-data" / "robots")
    for path in candidates:
        if path.is_dir():
            return path.resolve()
    return None


def package_dirs() -> list[str]:
    """Directories that resolve ``package://`` mesh URIs of ``example-robot-data`` URDFs.

    Both ``package://example-robot-data/robots/<pkg>/...`` and ``package://<pkg>/...`` forms
    are covered. Empty when the package is not installed.
    """
    robots = robots_dir()
    if robots is None:
        return []
    return [str(robots.parent.parent), str(robots)]


@functools.lru_cache(maxsize=1)
def _index() -> dict[str, Path]:
    robots = robots_dir()
    if robots is None:
        return {}
    files = sorted(robots.glob("*/*/*.urdf"))
    stems: dict[str, list[Path]] = {}
    for path in files:
        stems.setdefault(path.stem, []).append(path)
    index: dict[str, Path] = {}
    for stem, paths in stems.items():
        if len(paths) == 1:
            index[stem] = paths[0]
        else:
            for path in paths:
                index[f"{path.relative_to(robots).parts[0]}/{stem}"] = path
    return index


def available() -> list[str]:
    """Names accepted by :func:`example_robot_urdf`, sorted; empty if not installed."""
    return sorted(_index())


def example_robot_urdf(name: str) -> Path:
    """Path of an ``example-robot-data`` URDF, by file stem (e.g. ``"ur5_robot"``).

    Args:
        name: a name from :func:`available`; a trailing ``.urdf`` is accepted.

    Returns:
        The URDF file's path.

    Raises:
        ModelError: package not installed, or no such name (the message lists the valid ones).
    """
    if robots_dir() is None:
        raise ModelError(
            "example-robot-data is not installed (pip install example-robot-data), or set "
            "EXAMPLE_ROBOT_DATA_DIR to its robots directory",
            name,
            argument="name",
        )
    key = name.removesuffix(".urdf")
    index = _index()
    if key not in index:
        raise ModelError(
            f"no example-robot-data URDF named {name!r}; valid names: {', '.join(available())}",
            name,
            argument="name",
        )
    return index[key]
