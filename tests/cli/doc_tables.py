"""Comparing a table pasted in the docs with the one a command prints today.

A pasted number is checked to the digits it states (and a relative tolerance), never as a
string: a dead-beat law's spectral radius of ``2.4e-13`` is rounding noise that differs from
one CPU to the next, so numbers below ``floor`` in magnitude only have to be below it on both
sides; counts (integers) must be equal. Large counts and bounds are masked by the caller.
The words around the numbers must be identical.
"""

from __future__ import annotations

import re

#: a decimal number as the tables print it (sign, digits, fraction, exponent)
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")


def _unit(text: str) -> float:
    """One unit in the last digit ``text`` states (``0.9816`` -> 1e-4, ``2.39e-13`` -> 1e-15)."""
    mantissa, _, exponent = text.lower().lstrip("+-").partition("e")
    decimals = len(mantissa.split(".", 1)[1]) if "." in mantissa else 0
    return 10.0 ** (int(exponent or 0) - decimals)


def cell_mismatch(doc: str, run: str, *, rtol: float, floor: float) -> str | None:
    """Why cell ``run`` does not say what cell ``doc`` says, or ``None`` if it does.

    Args:
        doc: the cell as the docs paste it.
        run: the cell as the command printed it.
        rtol: relative tolerance on numbers [-].
        floor: numbers below this in magnitude on both sides count as equal (rounding level).
    """
    doc_words, run_words = NUMBER.split(doc), NUMBER.split(run)
    if doc_words != run_words:
        return f"words differ: {doc!r} vs {run!r}"
    for a_text, b_text in zip(NUMBER.findall(doc), NUMBER.findall(run), strict=True):
        a, b = float(a_text), float(b_text)
        if not re.search(r"[.eE]", a_text + b_text):  # counts (trials, samples): exact
            if a != b:
                return f"{a_text} vs {b_text} in {doc!r} vs {run!r}"
            continue
        if abs(a) < floor and abs(b) < floor:
            continue
        if abs(a - b) > 1.5 * max(_unit(a_text), _unit(b_text)) + rtol * max(abs(a), abs(b)):
            return f"{a_text} vs {b_text} in {doc!r} vs {run!r}"
    return None
