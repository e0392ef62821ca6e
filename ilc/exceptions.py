"""Exceptions and warnings raised by :mod:`ilc`.

Every error the package raises on purpose derives from :class:`ILCError`; errors about bad
argument values also derive from :class:`ValueError` (through :class:`ILCValueError`), so
``except ValueError`` keeps working. Messages name the argument, the expected and the given value.
"""

from __future__ import annotations


class ILCError(Exception):
    """Base class of every exception raised by :mod:`ilc`."""


class ILCValueError(ILCError, ValueError):
    """An argument with a bad value (out of range, wrong type of option).

    Attributes:
        argument: name of the offending argument, when there is one.
    """

    def __init__(self, message: str, argument: str | None = None) -> None:
        super().__init__(message)
        self.argument = argument


class ShapeError(ILCValueError):
    """An array argument of the wrong shape (horizon, input or output count)."""


class MemoryBudgetError(ILCValueError):
    """A run whose arrays would not fit the memory budget, refused before they are allocated
    (:func:`ilc.memory.check_run_size`).

    Attributes:
        argument: the argument whose share is the largest (``plant``, ``max_trials``, ``law``).
        needed: the estimated peak [bytes].
        budget: the budget [bytes].
    """

    def __init__(
        self, message: str, argument: str | None = None, *, needed: float, budget: float
    ) -> None:
        super().__init__(message, argument)
        self.needed = needed
        self.budget = budget


class NonFiniteError(ILCValueError):
    """An array argument holding NaN or inf."""


class ModelRequiredError(ILCValueError):
    """A model-based law was given no model and the plant cannot serve as one (not linear)."""


class NotSetUpError(ILCError, RuntimeError):
    """A learning law used before :meth:`ilc.LearningLaw.setup` was called."""


class NoMonotonicGainError(ILCError):
    """No gain of the requested structure makes the learning law monotonically convergent.

    Attributes:
        best_gain: the gain with the smallest induced 2-norm of the trial-to-trial map.
        best_norm: that norm (>= 1).
    """

    def __init__(self, message: str, best_gain: object = None, best_norm: float = float("nan")):
        super().__init__(message)
        self.best_gain = best_gain
        self.best_norm = best_norm


class ILCWarning(UserWarning):
    """Base class of the warnings issued by :mod:`ilc`."""


class InitialOutputWarning(ILCWarning):
    """The reference's first sample differs from the plant's (fixed) initial output."""
