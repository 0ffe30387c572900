"""Text and table pages written straight into a PDF, in the standard PDF fonts.

Through matplotlib every string of a page is shaped by its text engine (tenths of a
millisecond each) and every PDF embeds its fonts: a report's ten or so text and
table pages cost about a second of CPU that way, as much as three figures. These
pages draw no data: they are lines of text at places the layout already chose, a
shaded table header and thin rules. Written here, in Helvetica (which every PDF
reader carries, so nothing is embedded) with Greek letters and mathematical signs
from the standard Symbol font, they take milliseconds, and their text stays
searchable and extractable. Widths come from the fonts' Adobe metrics that ship with
matplotlib, so right-aligned numbers end where they should.

Coordinates are PDF points (1/72 in) from the page's lower left corner.
"""

from __future__ import annotations

import unicodedata
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import matplotlib

#: The fonts of the pages: resource name → base font (the PDF standard 14 need no file).
_FONTS = {"F1": "Helvetica", "F2": "Helvetica-Bold", "F3": "Symbol"}
#: Baseline below the top of a line of text, as a share of the font size (Helvetica's
#: ascender is 0.718 em; accents reach a little higher).
ASCENT = 0.77
#: Distance between the baselines of a paragraph's lines, as a share of the font size.
LINE_PITCH = 1.2
#: Level of the pages' content-stream compression (text compresses well at any level).
_COMPRESS_LEVEL = 6


@dataclass(frozen=True)
class Text:
    """Lines of text whose first line's top is at ``top_pt``, starting (or ending) at ``x_pt``."""

    x_pt: float
    top_pt: float
    lines: tuple[str, ...]
    size_pt: float
    bold: bool = False
    right: bool = False  #: ``x_pt`` is where each line ends (numbers in a column)
    pitch_pt: float | None = None  #: baseline to baseline; default LINE_PITCH × size


@dataclass(frozen=True)
class Box:
    """A filled rectangle, its lower left corner at (``x_pt``, ``y_pt``)."""

    x_pt: float
    y_pt: float
    width_pt: float
    height_pt: float
    grey: float  #: 0 black … 1 white


@dataclass(frozen=True)
class Rule:
    """A horizontal line at height ``y_pt`` from ``x0_pt`` to ``x1_pt``."""

    x0_pt: float
    x1_pt: float
    y_pt: float
    grey: float
    width_pt: float


@dataclass(frozen=True)
class Page:
    """One page: its size and what is drawn on it, in order."""

    width_pt: float
    height_pt: float
    items: tuple[Text | Box | Rule, ...]


# ---------------------------------------------------------------- font metrics


@lru_cache(maxsize=4)
def _afm(name: str) -> dict[str, tuple[int, float]]:
    """Glyph name → (code in the font's own encoding, -1 if none; advance [1/1000 em])
    of a standard font, from the Adobe metrics that ship with matplotlib."""
    path = Path(matplotlib.get_data_path()) / "fonts" / "pdfcorefonts" / f"{name}.afm"
    glyphs = {}
    for line in path.read_text(encoding="latin-1").splitlines():
        if line.startswith("C "):
            fields = dict(p.strip().split(" ", 1) for p in line.split(";") if " " in p.strip())
            glyphs[fields["N"]] = (int(fields["C"]), float(fields["WX"]))
    return glyphs


#: Character → (its byte in the font, its advance [1/1000 em]).
_Codes = dict[str, tuple[int, float]]


@lru_cache(maxsize=1)
def _tables() -> tuple[_Codes, _Codes, dict[int, float]]:
    """Character → (byte, width) in WinAnsi Helvetica and in Symbol; Helvetica-Bold's
    width of each WinAnsi byte."""
    from fontTools.agl import UV2AGL, toUnicode

    regular, bold, symbol_glyphs = _afm("Helvetica"), _afm("Helvetica-Bold"), _afm("Symbol")
    latin: dict[str, tuple[int, float]] = {}
    bold_widths: dict[int, float] = {}
    for byte in range(32, 256):
        try:
            char = bytes([byte]).decode("cp1252")
        except UnicodeDecodeError:
            continue
        glyph = UV2AGL.get(ord(char), "space")
        latin[char] = (byte, regular.get(glyph, regular["space"])[1])
        bold_widths[byte] = bold.get(glyph, bold["space"])[1]
    symbol: dict[str, tuple[int, float]] = {}
    for glyph, (code, width) in symbol_glyphs.items():
        char = toUnicode(glyph)
        if code >= 0 and len(char) == 1 and char not in latin:
            symbol[char] = (code, width)
    # The Adobe names of these Symbol glyphs map to look-alike code points (Ω → Ohm sign).
    for char, glyph in (("Ω", "Omega"), ("Δ", "Delta"), ("μ", "mu")):
        symbol[char] = symbol_glyphs[glyph]
    return latin, symbol, bold_widths


def _runs(text: str) -> Iterator[tuple[str, bytes, float]]:
    """``text`` as runs of (font, bytes, width [1/1000 em]); bold is the caller's choice.

    A character in neither font is replaced by its compatibility form (₁ → 1) or ``?``.
    """
    latin, symbol, _ = _tables()
    font, data, width = "", bytearray(), 0.0
    for char in text:
        if char not in latin and char not in symbol:
            plain = unicodedata.normalize("NFKC", char)
            char = plain if len(plain) == 1 and (plain in latin or plain in symbol) else "?"
        kind = "latin" if char in latin else "symbol"
        code, advance = latin[char] if kind == "latin" else symbol[char]
        if kind != font and data:
            yield font, bytes(data), width
            data, width = bytearray(), 0.0
        font = kind
        data.append(code)
        width += advance
    if data:
        yield font, bytes(data), width


def text_width_pt(text: str, size_pt: float, bold: bool = False) -> float:
    """Width of ``text`` set in Helvetica (bold: Helvetica-Bold) at ``size_pt`` [pt]."""
    return _width_pt(list(_runs(text)), size_pt, bold)


def _width_pt(runs: Sequence[tuple[str, bytes, float]], size_pt: float, bold: bool) -> float:
    """Width [pt] of the runs of :func:`_runs`, the Latin ones in bold if ``bold``."""
    _latin, _symbol, bold_widths = _tables()
    total = 0.0
    for font, data, width in runs:
        if bold and font == "latin":
            width = sum(bold_widths[byte] for byte in data)
        total += width
    return total * size_pt / 1000.0


# ---------------------------------------------------------------- drawing


def _number(value: float) -> str:
    return f"{value:.2f}".rstrip("0").rstrip(".")


def _text_ops(item: Text) -> list[str]:
    ops = []
    pitch = item.pitch_pt if item.pitch_pt is not None else LINE_PITCH * item.size_pt
    latin_font = "F2" if item.bold else "F1"
    size = _number(item.size_pt)
    for k, line in enumerate(item.lines):
        if not line:
            continue
        baseline = item.top_pt - ASCENT * item.size_pt - k * pitch
        runs = list(_runs(line))
        x = item.x_pt - _width_pt(runs, item.size_pt, item.bold) if item.right else item.x_pt
        shows = [
            f"/{latin_font if font == 'latin' else 'F3'} {size} Tf <{data.hex()}> Tj"
            for font, data, _width in runs
        ]
        ops.append(f"BT 1 0 0 1 {_number(x)} {_number(baseline)} Tm {' '.join(shows)} ET")
    return ops


def _content(page: Page) -> bytes:
    ops = ["0 g"]
    for item in page.items:
        if isinstance(item, Text):
            ops.extend(_text_ops(item))
        elif isinstance(item, Box):
            ops.append(
                f"q {_number(item.grey)} g {_number(item.x_pt)} {_number(item.y_pt)} "
                f"{_number(item.width_pt)} {_number(item.height_pt)} re f Q"
            )
        else:
            ops.append(
                f"q {_number(item.grey)} G {_number(item.width_pt)} w {_number(item.x0_pt)} "
                f"{_number(item.y_pt)} m {_number(item.x1_pt)} {_number(item.y_pt)} l S Q"
            )
    return "\n".join(ops).encode("ascii")


def _stream(data: bytes) -> bytes:
    """A compressed PDF stream object's body holding ``data``."""
    packed = zlib.compress(data, _COMPRESS_LEVEL)
    head = f"<< /Length {len(packed)} /Filter /FlateDecode >>\nstream\n".encode("ascii")
    return head + packed + b"\nendstream"


@lru_cache(maxsize=1)
def _symbol_cmap() -> bytes:
    """The Symbol font's codes → the characters they stand for, for text extraction.

    Without it readers take the glyphs' Adobe names, which give Ω as the Ohm sign.
    """
    _latin, symbol, _bold = _tables()
    by_code = {code: char for char, (code, _width) in symbol.items()}
    for char in ("Ω", "Δ", "μ"):  # the Greek letters, not their look-alikes
        by_code[symbol[char][0]] = char
    pairs = [f"<{code:02X}> <{ord(char):04X}>" for code, char in sorted(by_code.items())]
    blocks = [
        f"{len(chunk)} beginbfchar\n" + "\n".join(chunk) + "\nendbfchar"
        for chunk in (pairs[i : i + 100] for i in range(0, len(pairs), 100))
    ]
    return "\n".join(
        [
            "/CIDInit /ProcSet findresource begin 12 dict begin begincmap",
            "/CIDSystemInfo << /Registry (Adobe) /Ordering (UCS) /Supplement 0 >> def",
            "/CMapName /Adobe-Identity-UCS def /CMapType 2 def",
            "1 begincodespacerange <00> <FF> endcodespacerange",
            *blocks,
            "endcmap CMapName currentdict /CMap defineresource pop end end",
        ]
    ).encode("ascii")


def write_pdf(pages: Sequence[Page]) -> bytes:
    """A PDF holding ``pages`` in order (empty bytes for no page)."""
    if not pages:
        return b""
    objects: list[bytes] = []  # object k + 1 is objects[k]

    def add(body: bytes) -> int:
        objects.append(body)
        return len(objects)

    catalog = add(b"")  # filled in once the page tree's number is known
    tree = add(b"")
    to_unicode = add(_stream(_symbol_cmap()))
    # Helvetica in the WinAnsi encoding; Symbol in its own, with the characters it stands for.
    extra = {base: " /Encoding /WinAnsiEncoding" for base in _FONTS.values()}
    extra["Symbol"] = f" /ToUnicode {to_unicode} 0 R"
    fonts = {
        resource: add(f"<< /Type /Font /Subtype /Type1 /BaseFont /{base}{extra[base]} >>".encode())
        for resource, base in _FONTS.items()
    }
    resources = " ".join(f"/{name} {number} 0 R" for name, number in fonts.items())
    kids = []
    for page in pages:
        contents = add(_stream(_content(page)))
        kids.append(
            add(
                f"<< /Type /Page /Parent {tree} 0 R /MediaBox [0 0 {_number(page.width_pt)} "
                f"{_number(page.height_pt)}] /Resources << /Font << {resources} >> >> "
                f"/Contents {contents} 0 R >>".encode("ascii")
            )
        )
    objects[catalog - 1] = f"<< /Type /Catalog /Pages {tree} 0 R >>".encode("ascii")
    objects[tree - 1] = (
        f"<< /Type /Pages /Kids [{' '.join(f'{k} 0 R' for k in kids)}] /Count {len(kids)} >>"
    ).encode("ascii")
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for number, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += f"{number} 0 obj\n".encode("ascii") + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode("ascii")
    out += b"".join(f"{offset:010d} 00000 n \n".encode("ascii") for offset in offsets)
    out += (
        f"trailer\n<< /Size {len(objects) + 1} /Root {catalog} 0 R >>\nstartxref\n{xref}\n%%EOF\n"
    ).encode("ascii")
    return bytes(out)
