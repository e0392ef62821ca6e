"""Named-column tables on disk: the CSV and ``.npz`` plumbing under the trial and feedforward files.

A CSV table is one header line of column names followed by one line of numbers per sample;
lines that are blank or start with ``#`` are skipped. Numbers are written with Python's
shortest round-trip ``repr``, so a value read back is bit-for-bit the value written. Columns
named ``<kind>:<joint>`` (``q:elbow``) are grouped by :func:`joint_columns`.

Every write is atomic (:mod:`twolink_pin._io`: a temporary file in the destination's
directory, fsynced, then :func:`os.replace`); a failed write leaves no temporary behind.
Read errors raise :class:`~twolink_pin.exceptions.TrialLogError` naming the file, the line or
column, and what was expected.
"""

from __future__ import annotations

import csv
import io
import os
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twolink_pin._io import atomic_write_bytes, atomic_write_text
from twolink_pin.exceptions import InputError, TrialLogError
from twolink_pin.session._safe_files import UnsafeFile, read_regular

FloatArray = NDArray[np.float64]

__all__ = [
    "as_path",
    "check_joints",
    "file_format",
    "joint_columns",
    "read_csv_table",
    "read_log_bytes",
    "read_npz",
    "write_csv_table",
    "write_npz",
]


def as_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path`, or an :class:`InputError` for a non-path."""
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(f"path: expected a file path, got {path!r}", "path")
    return Path(path)


def file_format(path: Path, format: str | None) -> str:
    """The file format: ``format`` if given, else from the suffix of ``path``."""
    fmt = path.suffix.lower().lstrip(".") if format is None else format
    if fmt not in ("csv", "npz"):
        what = f"the suffix of {str(path)!r}" if format is None else repr(format)
        raise InputError(f"format: expected 'csv' or 'npz', got {what}", "format")
    return fmt


def read_csv_table(
    path: Path, blank: Callable[[str], bool] | None = None
) -> tuple[list[str], FloatArray]:
    """The header and the numbers of a CSV table.

    Args:
        path: the CSV file.
        blank: which columns (by name) may have blank fields, meaning "no value", read as NaN
            (a field ``nan`` or ``inf`` in them is refused, as only a blank says so).

    Returns:
        ``(header, data)``: the stripped column names, and a float array of shape
        ``(K, len(header))`` (``K`` may be 0).

    Raises:
        TrialLogError: unreadable file, no header, an empty or repeated column name, a line with
            the wrong number of fields, or a field that is not a number.
    """
    try:
        text = read_log_bytes(path).decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise TrialLogError(f"path: cannot read {str(path)!r}: {exc}", "path") from None
    lines = [
        (number, line)
        for number, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise TrialLogError(f"{path}: expected a header line of column names, got none", "path")
    _check_extent(path, lines)
    try:
        rows = list(csv.reader(line for _, line in lines))
    except csv.Error as exc:  # a field over the csv module's limit (131,072 characters)
        raise TrialLogError(f"{path}: not a CSV table: {exc}", "path") from None
    header = [name.strip() for name in rows[0]]
    if header and all(_is_number(name) for name in header):
        raise TrialLogError(
            f"{path}: expected a header line of column names (t, q:<joint>, ...) first, got a "
            f"line of numbers ({lines[0][1][:40]!r}): the log has no header",
            "path",
        )
    for i, name in enumerate(header):
        if not name:
            raise TrialLogError(f"{path}: column {i + 1} of the header has no name", "path")
        if name in header[:i]:
            raise TrialLogError(f"{path}: column {name!r} appears twice", "path", column=name)
    body = rows[1:]
    for sample, row in enumerate(body):
        if len(row) != len(header):
            raise TrialLogError(
                f"{path}: line {lines[sample + 1][0]} (sample {sample}) has {len(row)} fields, "
                f"expected {len(header)} as in the header",
                "path",
                sample=sample,
            )
    body = _blanks_as_nan(path, header, body, blank)
    try:
        data = np.array(body, dtype=np.float64).reshape(len(body), len(header))
    except ValueError:
        for sample, row in enumerate(body):
            for name, field in zip(header, row, strict=True):
                try:
                    float(field)
                except ValueError:
                    raise TrialLogError(
                        f"{path}: {name}: expected a number at sample {sample} "
                        f"(line {lines[sample + 1][0]}), got {field.strip()[:40]!r}",
                        "path",
                        column=name,
                        sample=sample,
                    ) from None
        raise  # pragma: no cover - numpy refused what float() accepts
    return header, data


def _blanks_as_nan(
    path: Path, header: list[str], body: list[list[str]], blank: Callable[[str], bool] | None
) -> list[list[str]]:
    """``body`` with the blank fields of the ``blank`` columns as ``"nan"``; a non-finite
    number written in them refused (naming the column and the sample)."""
    columns = [] if blank is None else [(i, c) for i, c in enumerate(header) if blank(c)]
    if not columns:
        return body
    for sample, row in enumerate(body):
        for i, name in columns:
            field = row[i].strip()
            if not field:
                row[i] = "nan"
            elif _is_number(field) and not np.isfinite(float(field)):
                raise TrialLogError(
                    f"{path}: {name}: non-finite value {field[:40]!r} at sample {sample}; "
                    "expected a number, or a blank where there is no value",
                    "path",
                    column=name,
                    sample=sample,
                )
    return body


#: bounds checked before a log is parsed: file size [bytes], columns, samples, line length
MAX_LOG_BYTES, MAX_COLUMNS, MAX_ROWS, MAX_LINE = 1 << 30, 4096, 10_000_000, 1 << 20


def read_log_bytes(path: Path) -> bytes:
    """The bytes of a log file: a regular file (a link to one is followed) of at most
    :data:`MAX_LOG_BYTES`, checked before reading (a FIFO or a device is refused, not read).

    Raises:
        TrialLogError: missing, not a regular file, or too large.
    """
    try:
        return read_regular(path, limit=MAX_LOG_BYTES, follow=True)[0]
    except UnsafeFile as exc:
        raise TrialLogError(f"path: {str(path)!r} {exc.reason}", "path") from None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _check_extent(path: Path, lines: list[tuple[int, str]]) -> None:
    """Refuse a table too wide, too long or with a line too long, before parsing it."""
    columns = lines[0][1].count(",") + 1
    if columns > MAX_COLUMNS:
        raise TrialLogError(
            f"{path}: the header has {columns} columns, more than the {MAX_COLUMNS} a log may "
            "have (t and q, v, tau per joint)",
            "path",
        )
    if len(lines) - 1 > MAX_ROWS:
        raise TrialLogError(
            f"{path}: {len(lines) - 1} samples, more than the {MAX_ROWS} a log may have", "path"
        )
    for number, line in lines:
        if len(line) > MAX_LINE:
            raise TrialLogError(
                f"{path}: line {number} has {len(line)} characters, more than the {MAX_LINE} a "
                "line of a log may have",
                "path",
                sample=max(number - 2, 0),
            )


def write_csv_table(path: str | os.PathLike[str], header: Sequence[str], data: FloatArray) -> Path:
    """Write a CSV table atomically.

    Args:
        path: destination file; its directory must exist.
        header: the column names.
        data: float array of shape ``(K, len(header))``.

    Returns:
        The destination as a :class:`~pathlib.Path`.
    """
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(header)
    for row in np.asarray(data, dtype=np.float64).tolist():
        out.write(",".join(map(repr, row)))
        out.write("\n")
    return atomic_write_text(path, out.getvalue())


def read_npz(path: Path, allowed: Sequence[str]) -> dict[str, NDArray[Any]]:
    """The arrays of an ``.npz`` file (no pickles).

    Args:
        path: the ``.npz`` file.
        allowed: the keys it may hold.

    Returns:
        A dict key -> array.

    Raises:
        TrialLogError: unreadable file, or a key outside ``allowed``.
    """
    data = read_log_bytes(path)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise TrialLogError(f"path: cannot read {str(path)!r} as .npz: {exc}", "path") from None
    extra = [key for key in arrays if key not in allowed]
    if extra:
        raise TrialLogError(
            f"{path}: unexpected arrays {', '.join(extra)}; expected only {', '.join(allowed)}",
            "path",
            column=extra[0],
        )
    return arrays


def write_npz(path: str | os.PathLike[str], arrays: Mapping[str, NDArray[Any]]) -> Path:
    """Write arrays to an ``.npz`` file atomically (uncompressed, no pickles).

    Args:
        path: destination file; its directory must exist. No ``.npz`` suffix is appended.
        arrays: key -> array.

    Returns:
        The destination as a :class:`~pathlib.Path`.
    """
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **arrays)
    return atomic_write_bytes(path, buffer.getvalue())


def write_signals(
    path: Path,
    format: str | None,
    t: NDArray[Any],
    signals: Sequence[tuple[str, NDArray[Any]]],
    joint_names: Sequence[str],
) -> Path:
    """Write per-joint signals on a time base as CSV (columns ``t``, ``<kind>:<joint>``) or as
    ``.npz`` (arrays ``t``, one per kind, ``joint_names``), atomically.

    Args:
        path: destination file; its directory must exist.
        format: ``"csv"`` or ``"npz"``; ``None`` takes it from the suffix of ``path``.
        t: times ``(K,)`` [s].
        signals: ``(kind, array (K, n))`` pairs, in column order.
        joint_names: the ``n`` joints, in the arrays' column order.

    Returns:
        The destination as a :class:`~pathlib.Path`.
    """
    if file_format(path, format) == "npz":
        arrays: dict[str, NDArray[Any]] = {"t": t, **dict(signals)}
        arrays["joint_names"] = np.array(joint_names, dtype=np.str_)
        return write_npz(path, arrays)
    header = ["t"] + [f"{kind}:{j}" for kind, _ in signals for j in joint_names]
    return write_csv_table(path, header, np.column_stack([t, *[arr for _, arr in signals]]))


def joint_columns(
    path: Path, header: Sequence[str], kinds: Sequence[str], joint_names: Sequence[str] | None
) -> tuple[tuple[str, ...], dict[str, list[int] | None]]:
    """Group ``<kind>:<joint>`` columns by kind, in the order of ``joint_names``.

    The joints are those of the first kind (e.g. ``q``); every other kind must have a column
    for each of them or for none.

    Args:
        path: the file, for messages.
        header: the column names, other than ``t``.
        kinds: the column kinds (prefixes), the first one required.
        joint_names: the joints expected, in the order wanted; ``None`` takes the file's.

    Returns:
        ``(joint_names, columns)``: the joints, and for each kind the column indices into
        ``header`` in joint order (``None`` for a kind with no column).

    Raises:
        TrialLogError: a column of another form, or missing or extra joints.
    """
    by_kind: dict[str, dict[str, int]] = {kind: {} for kind in kinds}
    for i, name in enumerate(header):
        kind, sep, joint = name.partition(":")
        if not sep or kind not in by_kind or not joint:
            wanted = ", ".join(f"{k}:<joint>" for k in kinds)
            raise TrialLogError(
                f"{path}: unexpected column {name!r}; expected t, {wanted}", "path", column=name
            )
        by_kind[kind][joint] = i
    first = kinds[0]
    names = tuple(by_kind[first]) if joint_names is None else tuple(joint_names)
    check_joints(str(path), first, list(by_kind[first]), names, "path")
    columns: dict[str, list[int] | None] = {first: [by_kind[first][j] for j in names]}
    for kind in kinds[1:]:
        found = by_kind[kind]
        if not found:
            columns[kind] = None
            continue
        missing = [j for j in names if j not in found]
        if missing:
            raise TrialLogError(
                f"{path}: {kind}:{missing[0]}: columns {kind}:<joint> are missing for joints "
                f"{', '.join(missing)}; give {kind} for every joint or for none",
                "path",
                column=f"{kind}:{missing[0]}",
            )
        check_joints(str(path), kind, list(found), names, "path")
        columns[kind] = [found[j] for j in names]
    return names, columns


def check_joints(
    where: str, kind: str, found: Sequence[str], expected: Sequence[str], argument: str
) -> None:
    """Refuse joints missing from ``found`` or not in ``expected``.

    Args:
        where: the file or record, for messages.
        kind: the column kind (``q``), for messages.
        found: the joints the log has.
        expected: the joints of the robot.
        argument: the argument to blame.

    Raises:
        TrialLogError: listing the missing joints, the extra joints, or both.
        InputError: ``expected`` names a joint twice.
    """
    if len(set(expected)) != len(expected):
        raise InputError(
            f"joint_names: expected distinct names, got {list(expected)}", "joint_names"
        )
    missing = [j for j in expected if j not in found]
    extra = [j for j in found if j not in expected]
    parts = []
    if missing:
        parts.append(f"missing joints {', '.join(missing)}")
    if extra:
        parts.append(f"extra joints {', '.join(extra)} (not joints of the robot)")
    if parts:
        column = f"{kind}:{(missing or extra)[0]}"
        raise TrialLogError(
            f"{where}: {'; '.join(parts)}; the robot's joints are {', '.join(expected)}",
            argument,
            column=column,
        )
