"""An :class:`~twolink_pin.experiments.setup.ILCSetup` to JSON and back, for a session's
``config.json``.

``ILCSetup.to_dict()`` gives every parameter, JSON-ready, the PD gains as used (a PD design's
``wn`` and ``zeta`` are then dropped: the gains they gave are kept); this module adds the way back,
:func:`setup_from_dict`, without touching the set-up module: each dataclass field of
``ILCSetup`` is taken from the dict (lists become tuples, the law's dict a
:class:`~twolink_pin.experiments.setup.LawSpec`), keys that ``to_dict`` derives (``n_samples``)
are skipped, and the rebuilt set-up must give the very same dict again, so a configuration that
this version of the library would read differently is refused rather than silently changed.
When ``ILCSetup`` has its own ``from_dict``, that is used instead.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from twolink_pin.exceptions import InputError, SessionStoreError

if TYPE_CHECKING:  # pragma: no cover
    from twolink_pin.experiments.setup import ILCSetup

__all__ = ["setup_from_dict", "setup_to_dict"]


def _plain(value: Any) -> Any:
    """``value`` as JSON gives it back (tuples -> lists, keys -> str)."""
    return json.loads(json.dumps(value, allow_nan=False))


def setup_to_dict(setup: ILCSetup, gains: Any = None) -> dict[str, Any]:
    """``setup.to_dict(gains)``, as JSON reads it back (``gains``: the PD gains ``(kp, kd)``
    when already worked out).

    Raises:
        InputError: ``setup`` is not an ``ILCSetup``, or holds values JSON cannot keep.
    """
    from twolink_pin.experiments.setup import ILCSetup

    if not isinstance(setup, ILCSetup):
        raise InputError(f"setup: expected an ILCSetup, got {type(setup).__name__}", "setup")
    try:
        data = dict(_plain(setup.to_dict(gains)))
    except (TypeError, ValueError) as exc:
        raise InputError(f"setup: cannot be written as JSON: {exc}", "setup") from None
    if isinstance(data.get("kp"), list) and isinstance(data.get("kd"), list):
        # the gains as used are written out: a PD design (wn, zeta) that gave them is spent
        for key in ("wn", "zeta"):
            if key in data:
                data[key] = None
    return data


def _tuples(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    return value


def _field_value(name: str, value: Any, setup_type: type) -> Any:
    from twolink_pin.experiments.setup import LawSpec

    if name == "law" and isinstance(value, Mapping):
        return LawSpec(**{k: _tuples(v) for k, v in value.items()})
    hint = str(setup_type.__annotations__.get(name, ""))
    if isinstance(value, Mapping) and "Mapping" in hint:
        return {k: _tuples(v) for k, v in value.items()}
    return _tuples(value)


def setup_from_dict(data: Mapping[str, Any], where: str = "config.json") -> ILCSetup:
    """The :class:`~twolink_pin.experiments.setup.ILCSetup` that :func:`setup_to_dict` wrote.

    Args:
        data: the dict.
        where: the file it came from, for messages.

    Returns:
        The set-up; ``setup_to_dict`` of it equals ``data``.

    Raises:
        SessionStoreError: a key this version does not know, a value it refuses, or a set-up
            that would not give ``data`` back (written by another version of the library).
    """
    from twolink_pin.experiments.setup import ILCSetup

    from_dict = getattr(ILCSetup, "from_dict", None)
    try:
        if callable(from_dict):
            setup = from_dict(dict(data))
        else:
            names = {f.name for f in dataclasses.fields(ILCSetup)}
            derived = set(_plain(ILCSetup().to_dict())) - names
            unknown = sorted(set(data) - names - derived)
            if unknown:
                raise SessionStoreError(
                    f"{where}: the set-up has keys this version of twolink-ilc does not know: "
                    f"{', '.join(unknown)}",
                    where,
                )
            kwargs = {k: _field_value(k, v, ILCSetup) for k, v in data.items() if k in names}
            setup = ILCSetup(**kwargs)
    except (TypeError, ValueError) as exc:
        raise SessionStoreError(f"{where}: cannot rebuild the set-up: {exc}", where) from None
    again = setup_to_dict(setup)
    if again != _plain(dict(data)):
        changed = sorted(k for k in set(again) | set(data) if again.get(k) != data.get(k))
        raise SessionStoreError(
            f"{where}: the set-up reads back differently in this version of twolink-ilc "
            f"(keys {', '.join(changed)}); open it with the version that wrote it",
            where,
        )
    return setup
