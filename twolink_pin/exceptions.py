"""Exceptions and warnings of :mod:`twolink_pin`, all in one place.

Every error the package raises on purpose derives from :class:`TwoLinkError`; errors about
bad values also derive from :class:`ValueError`, so ``except ValueError`` keeps working. Every
error has an :attr:`~TwoLinkError.argument`: the name of the argument (or, for a
:class:`ModelError`, the link or joint) it is about, ``None`` when it names none.

Every warning derives from :class:`TwoLinkWarning` (a :class:`UserWarning`), so
``warnings.simplefilter("ignore", TwoLinkWarning)`` silences the package and
``-W error::twolink_pin.exceptions.TwoLinkWarning`` turns its warnings into errors.
"""

from __future__ import annotations

from collections.abc import Sequence


class TwoLinkError(Exception):
    """Base class of every exception (and warning) raised by :mod:`twolink_pin`.

    Attributes:
        argument: name of the offending argument, link or joint; ``None`` when there is none.
    """

    argument: str | None = None


class ModelError(TwoLinkError, ValueError):
    """A robot description (URDF or parameters) that cannot give a valid rigid-body model.

    Args:
        message: what is wrong, naming the element or argument.
        element: name of the offending link or joint, when there is one.
        argument: name of the offending argument (e.g. ``"damping"``); default ``element``.

    Attributes:
        element: name of the offending link or joint, or ``None``.
        argument: ``argument`` if given, else ``element``.
    """

    def __init__(
        self, message: str, element: str | None = None, *, argument: str | None = None
    ) -> None:
        super().__init__(message)
        self.element = element
        self.argument = element if argument is None else argument


class InputError(TwoLinkError, ValueError):
    """An argument of the wrong shape, type or range, or with non-finite values.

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
        argument: the argument that held the name (``"frame"`` by default).
    """

    def __init__(self, frame: str, valid: Sequence[str], *, argument: str = "frame") -> None:
        self.frame = frame
        self.valid = list(valid)
        self.argument = argument
        super().__init__(f"frame {frame!r} not found; valid frames: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class SimulationError(TwoLinkError, RuntimeError):
    """A rollout that blew up (non-finite state, or joint speeds past the bound).

    Attributes:
        step: index of the sample at which it was detected.
        argument: the argument the failure points at (e.g. ``"max_speed"``), if any.
    """

    def __init__(
        self, message: str, step: int | None = None, *, argument: str | None = None
    ) -> None:
        super().__init__(message)
        self.step = step
        self.argument = argument


class ExecutorLost(TwoLinkError, RuntimeError):
    """The executor of a sweep can run nothing more (a Dask scheduler that went away): the sweep
    ends, its journal keeps the finished runs (resume it to run the others)."""


class ViewerError(TwoLinkError, RuntimeError):
    """The live meshcat server did not start, or stopped answering."""


class TwoLinkWarning(TwoLinkError, UserWarning):
    """Base class of every warning issued by :mod:`twolink_pin`.

    A :class:`UserWarning`; it also derives from :class:`TwoLinkError`, so a warning turned
    into an error (``-W error``) is caught by ``except TwoLinkError`` like the package's errors.
    """


class ModelWarning(TwoLinkWarning):
    """A robot description that loads, but holds something the model ignores (e.g. a joint's
    Coulomb friction, which the dynamics do not include)."""


class TrialLogError(InputError):
    """A measured trial log that cannot be used (missing or extra joints, NaN, time that does
    not increase, a gap, a jump of more than pi, too short for the grid, a malformed file).

    Attributes:
        argument: name of the offending argument (e.g. ``"path"`` or ``"trial"``).
        column: the offending column (``"t"``, ``"q:<joint>"``, ``"v:<joint>"``,
            ``"tau:<joint>"``), when there is one.
        sample: 0-based index of the offending sample in the log, when there is one.
    """

    def __init__(
        self,
        message: str,
        argument: str | None = None,
        column: str | None = None,
        sample: int | None = None,
    ) -> None:
        super().__init__(message, argument)
        self.column = column
        self.sample = sample


class SessionStoreError(TwoLinkError, RuntimeError):
    """A session directory that cannot be created, opened or written as asked.

    Attributes:
        directory: the session directory.
    """

    def __init__(self, message: str, directory: str | None = None) -> None:
        super().__init__(message)
        self.directory = directory


class SessionLockedError(SessionStoreError):
    """A session directory that another process holds open for writing.

    Attributes:
        directory: the session directory.
        pid: process id of the holder, when it could be read from the lock file.
    """

    def __init__(self, message: str, directory: str | None = None, pid: int | None = None) -> None:
        super().__init__(message, directory)
        self.pid = pid


class RobotError(TwoLinkError, RuntimeError):
    """A robot that cannot be reached, configured or driven as asked (its client library
    missing, a connection refused, homing that does not settle).

    Attributes:
        argument: the offending argument (e.g. ``"host"``), when there is one.
    """

    def __init__(self, message: str, argument: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument


class TrialAborted(RobotError):
    """A trial stopped on the robot before its end; nothing is learned from it.

    Attributes:
        cause: why: ``"tracking"`` (the tracking error passed its bound), ``"reflex"`` (the
            robot's own safety reflex), ``"network"`` (the connection broke), ``"interrupted"``
            (Ctrl-C or SIGTERM), ``"control"`` (another error the robot reported).
        sample: the 0-based control cycle (or ILC sample) at which it stopped, when known.
    """

    def __init__(self, message: str, cause: str, sample: int | None = None) -> None:
        super().__init__(message)
        self.cause = cause
        self.sample = sample


class UncommittedTrialWarning(TwoLinkWarning):
    """A trial directory the session's manifest does not list (an interrupted commit's, or one
    a manifest shortened by one trial lost) was moved, unchanged, into the session's
    ``.uncommitted/`` directory instead of being deleted; the message says how to restore it."""


class VisualGeometryWarning(TwoLinkWarning):
    """An arm's visual geometry (meshes, shapes) could not be loaded; its dynamics are fine.

    Issued once, when :attr:`Arm.visual_model <twolink_pin.Arm.visual_model>` is first asked
    for; :attr:`Arm.visual_model_error <twolink_pin.Arm.visual_model_error>` keeps the reason.
    """


class ReferenceWarning(TwoLinkWarning):
    """A reference that starts away from the initial state."""


class IdentificationWarning(ModelWarning):
    """An identification whose data leave some parameter directions unidentified (the motion
    hardly excites them); the message names the directions, along which the estimates then
    lean on the prior."""
