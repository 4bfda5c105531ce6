"""Is a file what its suffix says? A look at its first bytes, before any reader runs.

A PNG named ``part.dxf`` reached the DXF readers, and the user read numpy's words
(``cannot reshape array of size 143 into shape (2)``; issue 24). Files of well-known
other formats are told by their signature, and binary content where a text format is
expected by its bytes, so the refusal is one line: ``not a DXF file (a PNG image)``.

Examples
--------
>>> import tempfile, pathlib
>>> f = pathlib.Path(tempfile.mkdtemp()) / "part.dxf"
>>> _ = f.write_bytes(b"\\x89PNG\\r\\n\\x1a\\n" + bytes(100))
>>> foreign_content(f, ".dxf")
'a PNG image'
>>> _ = f.write_text("0\\nSECTION\\n2\\nHEADER\\n0\\nENDSEC\\n0\\nEOF\\n")
>>> foreign_content(f, ".dxf") is None
True
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SIGNATURES", "TEXT_FORMATS", "foreign_content"]

#: Leading bytes of formats a part file is often confused with, and what each is.
SIGNATURES: tuple[tuple[bytes, str], ...] = (
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF87a", "a GIF image"),
    (b"GIF89a", "a GIF image"),
    (b"BM", "a BMP image"),
    (b"II*\x00", "a TIFF image"),
    (b"MM\x00*", "a TIFF image"),
    (b"%PDF", "a PDF document"),
    (b"PK\x03\x04", "a ZIP archive (or a file packed in one, such as DOCX or 3MF)"),
    (b"\x1f\x8b", "a gzip archive"),
    (b"7z\xbc\xaf\x27\x1c", "a 7-Zip archive"),
    (b"Rar!", "a RAR archive"),
    (b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1", "an OLE document (a DWG-era or Office file)"),
    (b"AC10", "a DWG drawing (export it as DXF)"),
    (b"ISO-10303-21", "a STEP file"),
    (b"glTF", "a binary glTF (GLB) file"),
)

#: Suffixes whose formats are text (a binary DXF has its own sentinel, accepted).
TEXT_FORMATS = (".dxf", ".svg", ".json", ".geojson", ".wkt", ".obj")

#: The sentinel that opens a binary DXF.
_BINARY_DXF = b"AutoCAD Binary DXF"
#: How much of a file is looked at.
_HEAD = 4096


def foreign_content(path: Path, suffix: str) -> str | None:
    """What the file at ``path`` is instead of a ``suffix`` file, or None if it may be one.

    Parameters
    ----------
    path : Path
        An existing regular file.
    suffix : str
        Its suffix, lower case with the dot.

    Returns
    -------
    str or None
        ``"a PNG image"`` and the like for a known other format, ``"binary content
        where text was expected"`` for a text format holding NUL bytes or many control
        characters, else None (the reader decides).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "p.json"
    >>> _ = f.write_bytes(bytes(range(256)))
    >>> foreign_content(f, ".json")
    'binary content where text was expected'
    >>> _ = f.write_bytes(b"%PDF-1.7 ...")
    >>> foreign_content(f, ".json")
    'a PDF document'
    >>> _ = f.write_bytes(b"glTF" + bytes(60))
    >>> foreign_content(f, ".glb") is None  # a format's own signature is fine
    True
    """
    try:
        with open(path, "rb") as stream:
            head = stream.read(_HEAD)
    except OSError:
        return None  # the reader reports an unreadable file in its words
    own = {".glb": b"glTF", ".step": b"ISO-10303-21", ".stp": b"ISO-10303-21"}.get(suffix)
    for magic, what in SIGNATURES:
        if head.startswith(magic) and magic != own:
            if magic == b"BM" and suffix not in TEXT_FORMATS:
                continue  # two bytes: too weak a sign in a binary mesh
            return what
    if suffix not in TEXT_FORMATS or (suffix == ".dxf" and head.startswith(_BINARY_DXF)):
        return None
    # Text in any 8-bit code page (old DXFs are in ANSI ones, not UTF-8) has no NUL and
    # next to no control characters; binary data has plenty.
    control = sum(1 for b in head if b < 9 or 13 < b < 32 and b != 26)
    if b"\x00" in head or control > 0.01 * len(head):
        return "binary content where text was expected"
    return None
