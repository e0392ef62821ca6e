"""Exceptions raised by :mod:`twolink_pin`.

Every error the package raises on purpose derives from :class:`TwoLinkError`; errors about
bad values also derive from :class:`ValueError`, so ``except ValueError`` keeps working.
"""

from __future__ import annotations

from collections.abc import Sequence


class TwoLinkError(Exception):
    """Base class of every exception raised by :mod:`twolink_pin`."""


class ModelError(TwoLinkError, ValueError):
    """A robot description (URDF or parameters) that cannot give a valid rigid-body model.

    Attributes:
        element: name of the offending link or joint, when there is one.
    """

    def __init__(self, message: str, element: str | None = None) -> None:
        super().__init__(message)
        self.element = element


class InputError(TwoLinkError, ValueError):
    """An argument of the wrong shape, or with non-finite values.

    Attributes:
        argument: name of the offending argument.
    """

    def __init__(self, message: str, argument: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument


class FrameNotFound(TwoLinkError, KeyError):
    """A frame name that the model does not have.

    Attributes:
        frame: the name asked for.
        valid: the frame names the model does have.
    """

    def __init__(self, frame: str, valid: Sequence[str]) -> None:
        self.frame = frame
        self.valid = list(valid)
        super().__init__(f"frame {frame!r} not found; valid frames: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class SimulationError(TwoLinkError, RuntimeError):
    """A rollout that blew up (non-finite state, or joint speeds past the bound).

    Attributes:
        step: index of the sample at which it was detected.
    """

    def __init__(self, message: str, step: int | None = None) -> None:
        super().__init__(message)
        self.step = step


class ModelWarning(TwoLinkError, UserWarning):
    """A robot description that loads, but holds something the model ignores (e.g. a joint's
    Coulomb friction, which the dynamics do not include)."""


class IdentificationWarning(ModelWarning):
    """An identification whose data leave some parameter directions unidentified (the motion
    hardly excites them); the message names the directions, along which the estimates then
    lean on the prior."""
