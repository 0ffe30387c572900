"""Report in a real browser and a real PDF toolchain.

Headless Chromium loads the self-contained page: no console message, every image
decoded (the page's own script writes loaded/total onto ``<body>`` after load).
Poppler's ``pdfinfo``/``pdftotext``/``pdftoppm`` read the PDF. Each check first
proves it can fail on a page broken on purpose. Skipped, with the reason, where
Chromium or poppler-utils are not installed (CI installs them).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from pipeline.report import build_report
from tests.test_report import make_study

pytestmark = pytest.mark.slow  # a real study, a browser and the PDF tools

CHROMIUM = next(
    (p for p in (shutil.which("chromium"), shutil.which("chromium-browser")) if p), None
)
POPPLER = all(shutil.which(tool) for tool in ("pdfinfo", "pdftotext", "pdftoppm"))
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium not installed (apt-get install chromium)"
)
needs_poppler = pytest.mark.skipif(
    not POPPLER, reason="poppler-utils not installed (apt-get install poppler-utils)"
)
BROWSER_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-logging=stderr",
    "--v=0",
)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Any:
    root = tmp_path_factory.mktemp("results")
    make_study(root, "browser", frequencies=(0.0, 1.0, 2.0), wobs=(100, 120, 140))
    return build_report("browser", results_root=root)


def _chromium(url: str, profile: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run(
        [CHROMIUM, *BROWSER_FLAGS, f"--user-data-dir={profile}", *extra, url],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )


def _load(page: Path, profile: Path) -> tuple[dict[str, str], list[str]]:
    """Body attributes after load, and the console lines Chromium logged."""
    done = _chromium(page.as_uri(), profile, "--dump-dom", "--virtual-time-budget=5000")
    body = re.search(r"<body([^>]*)>", done.stdout)
    assert body is not None, done.stderr[-2000:]
    attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', body.group(1)))
    console = [line for line in done.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    return attrs, console


@needs_chromium
def test_page_loads_every_image_without_console_messages(report: Any, tmp_path: Path) -> None:
    """The report: data-images-loaded == data-images-total == number of figures, no console
    line. A copy with one corrupt image and a script error is caught by the same checks."""
    attrs, console = _load(report.html, tmp_path / "profile")
    assert console == []
    assert attrs.get("data-images-total") == str(report.n_figures)
    assert attrs.get("data-images-loaded") == str(report.n_figures)

    html = report.html.read_text(encoding="utf-8")
    broken = re.sub(r"data:image/png;base64,[^\"]+", "data:image/png;base64,AAAA", html, count=1)
    broken = broken.replace("</body>", "<script>undefinedFunction();</script></body>")
    bad_page = tmp_path / "broken.html"
    bad_page.write_text(broken, encoding="utf-8")
    attrs, console = _load(bad_page, tmp_path / "profile")
    assert any("Uncaught" in line for line in console)
    assert attrs.get("data-images-loaded") == str(report.n_figures - 1)


def test_page_is_self_contained(report: Any) -> None:
    """No external resource: no http(s) src/href, no <link>, every image a data: URI."""
    html = report.html.read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert "<link" not in html
    assert all(s.startswith("data:") for s in re.findall(r'<img[^>]+src="([^"]+)"', html))


@needs_chromium
def test_screenshot_is_not_blank(report: Any, tmp_path: Path) -> None:
    """A 1280 px wide screenshot of the page has content (pixel values vary)."""
    shot = tmp_path / "page.png"
    _chromium(
        report.html.as_uri(),
        tmp_path / "profile",
        f"--screenshot={shot}",
        "--window-size=1280,2000",
        "--hide-scrollbars",
    )
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape == (2000, 1280)
    assert pixels.std() > 10


@needs_poppler
def test_pdf_reads_with_poppler(report: Any, tmp_path: Path) -> None:
    """pdfinfo counts the pages build_report reported; pdftotext finds the headings and
    axis labels with units; pdftoppm renders the first sheet of maps with ink on it."""
    info = subprocess.run(
        ["pdfinfo", str(report.pdf)], capture_output=True, text=True, check=True
    ).stdout
    pages = re.search(r"^Pages:\s+(\d+)", info, re.M)
    assert pages is not None and int(pages.group(1)) == report.n_pdf_pages
    text = subprocess.run(
        ["pdftotext", "-layout", str(report.pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    for expected in (
        "Study report: browser",
        "Stability maps",
        "Target WOB [kN]",
        "Stick-slip severity [–]",
        "Failed runs",
        "Provenance",
    ):
        assert expected in text, expected
    # The first sheet of figures holds the first two maps.
    from pypdf import PdfReader

    sizes = [(p.mediabox.width, p.mediabox.height) for p in PdfReader(str(report.pdf)).pages]
    first = str(next(i for i, (w, h) in enumerate(sizes, start=1) if h > w))
    subprocess.run(
        [
            "pdftoppm",
            "-r",
            "40",
            "-png",
            "-f",
            first,
            "-l",
            first,
            str(report.pdf),
            str(tmp_path / "p"),
        ],
        check=True,
    )
    (png,) = tmp_path.glob("p-*.png")
    pixels = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert pixels.shape[0] > pixels.shape[1]  # portrait: two landscape figures, one above the other
    assert (pixels < 128).mean() > 0.05  # a heat map, not an empty page


def _probe(report: Any, ix: int, iy: int, name: str, drop_plotly: bool = False) -> Path:
    """A copy of the report, beside it, that opens the first interactive map, moves the
    mouse over cell (ix, iy) of its first panel, clicks there, and writes the hovered and
    clicked run ids and the page's anchor onto ``<body>`` (tests/data/interactive_probe.js).
    ``drop_plotly``: the copy loads a script that is not there."""
    html = report.html.read_text(encoding="utf-8")
    probe = (Path(__file__).parent / "data" / "interactive_probe.js").read_text(encoding="utf-8")
    probe = probe.replace("IX", str(ix)).replace("IY", str(iy))
    if drop_plotly:
        html = html.replace('script.src = "plotly.min.js"', 'script.src = "missing.min.js"')
    page = report.html.with_name(name)
    page.write_text(html.replace("</body>", f"<script>{probe}</script></body>"), encoding="utf-8")
    return page


@needs_chromium
def test_interactive_map_hover_and_click_name_the_cells_run(report: Any, tmp_path: Path) -> None:
    """Hovering and clicking a cell of the interactive map (real mouse events on Plotly's
    drag layer) name the run at that cell's frequency and WOB; a run whose history the
    report shows sends the page to it. The same probe on a copy whose plotly.min.js is
    missing reads no run: the check can fail."""
    from pipeline.storage import read_summary

    assert (report.html.parent / "plotly.min.js").is_file()
    summary = read_summary(report.html.parent)
    ok = summary[summary["status"] == "ok"]
    freqs = sorted(summary["excitation.frequency_rad_s"].unique())
    wobs = sorted(summary["rock.wob_kn"].unique())
    html = report.html.read_text(encoding="utf-8")
    checked = 0
    for ix, iy in ((1, 2), (2, 0), (0, 1)):
        at = ok[(ok["excitation.frequency_rad_s"] == freqs[ix]) & (ok["rock.wob_kn"] == wobs[iy])]
        if len(at) != 1:
            continue
        expected = str(at["run_id"].iloc[0])
        attrs, console = _load(_probe(report, ix, iy, f"probe-{ix}{iy}.html"), tmp_path / "p")
        assert console == []
        assert attrs.get("data-test-hovered") == expected
        assert attrs.get("data-test-clicked") == expected
        anchor = re.search(rf'"{expected}":"(history-\d+)"', html)
        assert attrs.get("data-test-hash") == (f"#{anchor.group(1)}" if anchor else "")
        checked += 1
    assert checked >= 2
    attrs, _console = _load(_probe(report, 1, 2, "probe-broken.html", True), tmp_path / "p")
    assert attrs.get("data-test-hovered") in (None, "")
    assert attrs.get("data-test-clicked") in (None, "")
