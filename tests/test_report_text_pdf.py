"""Text and table pages written straight to PDF: readable back, placed where asked, sized by
the fonts' own metrics."""

from __future__ import annotations

import io
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from pypdf import PdfReader

from pipeline.report.output.pdf import table_page, text_page
from pipeline.report.output.text_pdf import Box, Page, Rule, Text, text_width_pt, write_pdf
from pipeline.report.words.tables import Table

A4_LANDSCAPE = (842.0, 595.0)


def _page(*items: Text | Box | Rule) -> Page:
    return Page(*A4_LANDSCAPE, items)


def test_no_page_is_no_pdf() -> None:
    assert write_pdf([]) == b""


def test_pages_read_back_with_their_size_and_text() -> None:
    """Two pages: pypdf finds both, their size, and every line, Greek letters, dashes and
    signs included (Helvetica for Latin text, Symbol for the rest)."""
    first = "Target speed Ω_r – ω_ex ≤ 5 · 10² kN — 3 × 4"
    data = write_pdf(
        [
            _page(Text(40, 550, (first, "second line"), 10)),
            _page(Text(40, 550, ("Bold heading",), 14, bold=True), Box(40, 400, 100, 20, 0.9)),
        ]
    )
    reader = PdfReader(io.BytesIO(data))
    assert len(reader.pages) == 2
    assert [float(v) for v in reader.pages[0].mediabox] == [0.0, 0.0, *A4_LANDSCAPE]
    text = reader.pages[0].extract_text()
    assert first in text and "second line" in text
    assert "Bold heading" in reader.pages[1].extract_text()


def test_characters_in_neither_font_become_their_plain_form_or_a_question_mark() -> None:
    text = PdfReader(io.BytesIO(write_pdf([_page(Text(40, 550, ("x₁ 你",), 10))])))
    assert "x1 ?" in text.pages[0].extract_text()


def test_widths_are_the_adobe_metrics() -> None:
    """Helvetica's digits are 556/1000 em wide, its bold capital W 944, Symbol's Ω 768:
    closed-form widths of a string at a given size."""
    assert text_width_pt("0123", 10) == pytest.approx(4 * 5.56)
    assert text_width_pt("W", 10, bold=True) == pytest.approx(9.44)
    assert text_width_pt("Ω", 10) == pytest.approx(7.68)
    assert text_width_pt("", 10) == 0.0


@pytest.mark.skipif(shutil.which("pdftotext") is None, reason="needs poppler's pdftotext")
def test_right_aligned_numbers_end_where_asked(tmp_path: Path) -> None:
    """Numbers of different lengths set right-aligned at x = 500 pt: poppler puts each
    word's right edge there (within a hundredth of a point), and left-aligned text starts
    at its x."""
    path = tmp_path / "numbers.pdf"
    path.write_bytes(
        write_pdf(
            [
                _page(
                    Text(500, 500, ("7", "123.45", "-0.5"), 8, right=True, pitch_pt=10.4),
                    Text(60, 500, ("left",), 8),
                )
            ]
        )
    )
    html = subprocess.run(
        ["pdftotext", "-bbox", str(path), "-"], capture_output=True, text=True, check=True
    ).stdout
    words = {
        m.group(5): (float(m.group(1)), float(m.group(3)))
        for m in re.finditer(
            r'xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">([^<]+)<', html
        )
    }
    for number in ("7", "123.45", "-0.5"):
        assert words[number][1] == pytest.approx(500.0, abs=0.01)
    assert words["left"][0] == pytest.approx(60.0, abs=0.01)


def test_report_text_and_table_pages_keep_their_words_and_repeat_a_long_tables_header() -> None:
    """A text page with a heading and a table long enough for two pages: each page's
    text holds its title, the table's header on both pages, every row once."""
    pages = text_page("Provenance", [("Run", "ran from A to B")])
    rows = tuple((f"run{k:03d}", f"{k * 1.5:.1f}") for k in range(30))
    header = ("Run", "ROP [m/h]")
    table = Table("t", "Best runs by mean ROP", "Caption.", ("id", "rop"), header, rows)
    pages += table_page(table, "Best runs")
    reader = PdfReader(io.BytesIO(write_pdf(pages)))
    texts = [page.extract_text() for page in reader.pages]
    assert len(texts) == 3
    assert "Provenance" in texts[0] and "ran from A to B" in texts[0]
    assert "Best runs by mean ROP (page 1 of 2)" in texts[1]
    assert all("ROP [m/h]" in t for t in texts[1:])
    body = texts[1] + texts[2]
    assert all(body.count(f"run{k:03d}") == 1 for k in range(30))


def test_a_provenance_listing_of_forty_entries_fits_one_page() -> None:
    """Forty ``key: value`` lines: one page set as a listing, two as paragraph lines; the
    listing's page holds every entry."""
    from pipeline.report.output.pdf import text_pages

    entries = [("", "\n".join(f"key_{k}: value {k}" for k in range(40)))]
    assert text_pages(entries) == 2
    assert text_pages(entries, listing=True) == 1
    (page,) = text_page("Provenance", entries, listing=True)
    text = PdfReader(io.BytesIO(write_pdf([page]))).pages[0].extract_text()
    assert all(f"key_{k}: value {k}" in text for k in range(40))
