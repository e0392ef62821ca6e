"""Where the bundled URDF files live, in a built wheel and in a source checkout alike.

A wheel carries the top-level ``urdf/`` directory as the package resource ``twolink_pin/_urdf``
(``pyproject.toml``'s force-include). An editable install or a plain checkout has no such
resource, so the lookup falls back to ``<repository>/urdf``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from twolink_pin.exceptions import ModelError

#: The paper's arm, generated from :mod:`twolink_pin.model.urdf_template`.
PAPER_URDF = "two_link.urdf"


def _candidates(name: str) -> list[Path]:
    found: list[Path] = []
    try:
        traversable = resources.files("twolink_pin").joinpath("_urdf").joinpath(name)
        found.append(Path(str(traversable)))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover - zipped or odd loaders
        pass
    found.append(Path(__file__).resolve().parents[2] / "urdf" / name)
    return found


def bundled_urdf_path(name: str = PAPER_URDF) -> Path:
    """Path of a URDF file bundled with the package.

    Args:
        name: file name inside the bundled ``urdf`` directory; the paper's arm by default.

    Returns:
        An existing file path: the wheel's package resource when installed, else the checkout's
        ``urdf/`` file.

    Raises:
        ModelError: no such bundled file (the message lists where it looked).
    """
    candidates = _candidates(name)
    for path in candidates:
        if path.is_file():
            return path
    looked = ", ".join(str(p) for p in candidates)
    raise ModelError(f"bundled URDF {name!r} not found; looked in: {looked}", name, argument="name")
