"""A URDF source (a file path, XML text or XML bytes) read as text.

Files are read as bytes and decoded as the XML parser does: by their byte-order mark, else the
``encoding`` their XML declaration names (``ISO-8859-1``, ``UTF-16``, ``windows-1252``, ...),
else UTF-8. The parser (``expat``) reads the bytes first, so a stray byte is reported with its
line and column, as any other XML error. The decoded text keeps its XML declaration without the
``encoding`` pseudo-attribute (a ``str`` has no encoding; written back as UTF-8 and read again,
it would otherwise be decoded wrongly).

A string is XML text when it starts with ``<`` after white space and an optional byte-order
mark (which is dropped); otherwise it is a file path. Whatever cannot be either (a 5000
character string, a name the file system refuses) is a
:class:`~twolink_pin.exceptions.ModelError` on ``source``, never an ``OSError``.
"""

from __future__ import annotations

import codecs
import re
import xml.parsers.expat
from os import PathLike
from pathlib import Path

from twolink_pin.exceptions import ModelError
from twolink_pin.model.model_bounds import shown

#: Characters of a file path quoted in a message before it is cut.
_PATH_CHARS = 300

#: ``encoding="..."`` in an XML declaration at the start of decoded text.
_DECL_ENCODING = re.compile(r"""\A(\s*<\?xml\b[^>]*?)\s+encoding\s*=\s*(["'])[^"']*\2""")

#: byte-order marks, longest first, and the codec that removes them
_BOMS = ((codecs.BOM_UTF8, "utf-8-sig"), (codecs.BOM_UTF16_LE, "utf-16"),
         (codecs.BOM_UTF16_BE, "utf-16"))  # fmt: skip


def _declared_encoding(data: bytes, what: str) -> str | None:
    """Parse ``data`` with expat; the encoding its XML declaration names, or ``None``.

    Raises:
        ModelError: the bytes are not well-formed XML in their encoding, or it is unknown.
    """
    parser = xml.parsers.expat.ParserCreate()
    found: list[str | None] = [None]

    def declaration(version: str, encoding: str | None, standalone: int) -> None:
        found[0] = encoding

    parser.XmlDeclHandler = declaration
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        raise ModelError(f"URDF does not parse as XML ({what}): {exc}", argument="source") from None
    except (LookupError, ValueError, UnicodeError) as exc:  # an encoding Python cannot decode
        raise ModelError(
            f"URDF does not parse as XML ({what}): {shown(str(exc))}", argument="source"
        ) from None
    return found[0]


def decode_xml(data: bytes, what: str = "bytes") -> str:
    """XML bytes as text, decoded with the encoding the XML parser uses (see the module).

    Args:
        data: the whole document.
        what: what the bytes are, for messages (e.g. ``"file '/a/b.urdf'"``).

    Raises:
        ModelError: not well-formed XML, or an unknown encoding.
    """
    declared = _declared_encoding(data, what)
    encoding = next((codec for bom, codec in _BOMS if data.startswith(bom)), None)
    if encoding is None and data[:2] in (b"<\x00", b"\x00<"):  # UTF-16 without a mark
        encoding = "utf-16-le" if data[0] == 0x3C else "utf-16-be"
    encoding = encoding or declared or "utf-8"
    try:
        text = data.decode(encoding)
    except (LookupError, UnicodeDecodeError) as exc:  # pragma: no cover - expat read it
        raise ModelError(
            f"URDF is not {encoding} text ({what}): {exc}", argument="source"
        ) from None
    return _DECL_ENCODING.sub(r"\1", text, count=1)


def _as_path(source: str | PathLike[str]) -> Path:
    """``source`` as an existing file's path.

    Raises:
        ModelError: a directory, no such file, or a name the file system refuses.
    """
    try:
        path = Path(source)
        is_dir, is_file = path.is_dir(), path.is_file()
    except (OSError, ValueError, TypeError) as exc:  # ENAMETOOLONG, a NUL, a bytes path
        reason = getattr(exc, "strerror", None) or str(exc)
        size = f"a {len(source)}-character string " if isinstance(source, str) else ""
        raise ModelError(
            f"source: expected a URDF file path or XML text (starting with '<'), got "
            f"{size}{shown(str(source))}, which is neither ({reason})",
            argument="source",
        ) from None
    if is_dir:
        raise ModelError(
            f"source: expected a URDF file, got the directory {shown(str(source), _PATH_CHARS)}",
            str(path),
            argument="source",
        )
    if not is_file:
        raise ModelError(
            f"source: URDF file not found: {shown(str(path), _PATH_CHARS)}",
            str(path),
            argument="source",
        )
    return path


def read_urdf_source(source: str | bytes | PathLike[str]) -> tuple[str, Path | None]:
    """The URDF text and, for a file, its resolved path.

    Args:
        source: a file path; XML text (a string starting with ``<``, after white space and an
            optional byte-order mark); or the XML document as ``bytes``.

    Raises:
        ModelError: not a string, bytes or path; an empty string; a directory, no such file or
            an unreadable one; a string that is neither a path nor XML; bytes that are not
            well-formed XML in their declared encoding.
    """
    if isinstance(source, (bytes, bytearray)):
        return decode_xml(bytes(source)), None
    if isinstance(source, str):
        stripped = source.lstrip()
        body = stripped[1:] if stripped.startswith("\ufeff") else source  # drop a BOM
        if body.lstrip().startswith("<"):
            return body, None
        if not body.strip():
            raise ModelError(
                f"source: expected a URDF path or XML string, got {shown(source)}",
                argument="source",
            )
    elif not isinstance(source, PathLike):
        raise ModelError(
            f"source: expected a URDF path or XML string, got {type(source)!r}", argument="source"
        )
    path = _as_path(source)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelError(
            f"source: cannot read {shown(str(path), _PATH_CHARS)}: {exc.strerror}",
            str(path),
            argument="source",
        ) from None
    return decode_xml(data, f"file {shown(str(path), _PATH_CHARS)}"), path.resolve()
