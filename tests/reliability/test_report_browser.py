"""The report as a person sees it (issue 23): ``report.html`` opened in a real browser
(headless Chromium from the system's packages).

Every figure on the page loads (the browser decoded each embedded PNG: a natural width
above zero), no table is empty, and every number the page *shows* — the text the browser
renders for each ``data-key`` element — equals report.json's value at that JSON pointer to
the digits shown.  The page is the one the default-tier test builds
(:mod:`tests.reliability.test_report`: analytic surrogates, short solver passages).

Slow tier; skipped, saying so, when Chromium is not installed (``make browser`` or
``apt-get install chromium``).  :func:`screenshot_sections` is also what made the
screenshot in ``docs/`` (``python -m tests.reliability.test_report_browser REPORT_DIR OUT``).
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from reliability.report import resolve_pointer

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))
                 if p), None)
WIDTH = 1200  # px: a laptop's browser window
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars")

#: Run after the page has loaded: writes what the browser made of the page into the DOM,
#: which --dump-dom then returns.
PROBE = """<script>window.addEventListener("load", function () {
  for (const img of document.images) {
    img.setAttribute("data-natural-width", String(img.naturalWidth));
  }
  for (const el of document.querySelectorAll("[data-key]")) {
    el.setAttribute("data-shown", el.innerText);
  }
  const sections = [];
  for (const h of document.querySelectorAll("h2")) {
    const r = h.getBoundingClientRect();
    sections.push([h.innerText, Math.round(r.top + window.scrollY)]);
  }
  document.body.setAttribute("data-sections", JSON.stringify(sections));
  document.body.setAttribute("data-height", String(document.documentElement.scrollHeight));
});</script>"""


def _browser(args: list[str], page: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:  # a fresh profile every time
        return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}",
                               "--virtual-time-budget=10000", *args, page.as_uri()],
                              capture_output=True, text=True, timeout=timeout)


def rendered_dom(html_path: Path, work: Path, width: int = WIDTH) -> str:
    """The DOM of the page after the browser loaded it (``width`` pixels wide) and the
    probe ran."""
    probed = work / "probed.html"
    probed.write_text(html_path.read_text().replace("</body>", PROBE + "</body>"))
    r = _browser(["--dump-dom", f"--window-size={width},1000"], probed)
    assert r.returncode == 0 and 'data-height="' in r.stdout, r.stderr[-2000:]
    return r.stdout


class _Dom(HTMLParser):
    """Images, shown numbers, tables (cells' text) and the probe's section offsets."""

    def __init__(self):
        super().__init__()
        self.imgs, self.nums, self.tables = [], [], []
        self.body = {}
        self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "body":
            self.body = a
        elif tag == "img":
            self.imgs.append(a)
        elif tag == "table":
            self.tables.append([])
        elif tag in ("td", "th") and self.tables:
            self._cell = [tag, ""]
        if "data-key" in a:
            self.nums.append(a)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1].append(tuple(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data


def _half_digit(text: str) -> float:
    m = re.fullmatch(r"[+-]?[\d,]*\.?(\d*)(?:e([+-]\d+))?", text)
    assert m, text
    return 0.5 * 10.0 ** (int(m.group(2) or 0) - len(m.group(1))) * (1 + 1e-9)


def check_page(report_dir: Path, work: Path, width: int = WIDTH) -> dict:
    """The checks of this module on ``report_dir/report.html``; returns the parsed DOM's
    counts (for the caller's own assertions)."""
    doc = json.loads((report_dir / "report.json").read_text())
    dom = _Dom()
    dom.feed(rendered_dom(report_dir / "report.html", work, width))
    # every figure loads: one <img> per figure of report.json, each decoded by the browser
    shown = {a.get("data-figure") for a in dom.imgs}
    assert shown == set(doc["figures"]), set(doc["figures"]) ^ shown
    broken = [a.get("data-figure") for a in dom.imgs if int(a.get("data-natural-width", 0)) <= 0]
    assert not broken, f"images the browser could not decode: {broken}"
    # no empty table: every table has data cells and text in some of them
    assert dom.tables
    for i, cells in enumerate(dom.tables):
        data = [t for tag, t in cells if tag == "td"]
        assert data and any(t.strip() for t in data), f"table {i} is empty"
    # the numbers the page shows are report.json's
    assert len(dom.nums) > 300
    for a in dom.nums:
        key, text = a["data-key"], a.get("data-shown", "").strip()
        value = resolve_pointer(doc, key)
        if a.get("data-null"):
            assert value is None and text == "∞", (key, text)
            continue
        scale = float(a.get("data-scale", 1))
        assert abs(float(text.replace(",", "")) - scale * value) <= _half_digit(text), (key, text, value)
    return {"images": len(dom.imgs), "numbers": len(dom.nums), "tables": len(dom.tables),
            "sections": json.loads(dom.body["data-sections"]),
            "height": int(dom.body["data-height"])}


def screenshot_sections(report_dir: Path, out_dir: Path, *, width: int = WIDTH) -> list[Path]:
    """One PNG per section (``h2``) of the page: a screenshot of the whole page at
    ``width``, cut at the section headings."""
    from PIL import Image

    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        info = check_page(report_dir, Path(tmp), width)
        full = Path(tmp) / "page.png"
        r = _browser([f"--screenshot={full}", f"--window-size={width},{info['height']}"],
                     report_dir / "report.html")
        assert full.is_file(), r.stderr[-2000:]
        img = Image.open(full)
        tops = [0] + [top for _, top in info["sections"]] + [img.height]
        names = ["header"] + [re.sub(r"[^a-z0-9]+", "-", t.lower()).strip("-")
                              for t, _ in info["sections"]]
        paths = []
        for i, (a, b) in enumerate(zip(tops[:-1], tops[1:])):
            if b - a < 20:
                continue
            p = out_dir / f"{i:02d}-{names[i][:40]}.png"
            img.crop((0, a, img.width, min(b, img.height))).save(p)
            paths.append(p)
    return paths


pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed "
                                 "(make browser, or apt-get install chromium)")]


# the default tier's page (analytic surrogates, short passages), as its own module fixture
from tests.reliability.test_report import report  # noqa: E402,F401


def test_every_figure_loads_no_table_is_empty_and_the_numbers_are_the_json(report, tmp_path):
    root, _ = report
    counts = check_page(root / "out", tmp_path)
    assert counts["images"] == 22
    assert [t for t, _ in counts["sections"]][:2] == ["Summary", "passenger car (CRH2 motor car)"]


def test_a_broken_figure_is_caught(report, tmp_path):
    """The check can fail: one embedded PNG truncated to its signature."""
    root, _ = report
    bad = tmp_path / "bad"
    shutil.copytree(root / "out", bad)
    page = (bad / "report.html").read_text()
    page = re.sub(r'(data-figure="freight-sobol" src="data:image/png;base64,)[^"]+', r"\1iVBORw0KGgo=",
                  page, count=1)
    (bad / "report.html").write_text(page)
    with pytest.raises(AssertionError, match="freight-sobol"):
        check_page(bad, tmp_path)


def test_section_screenshots(report, tmp_path):
    root, _ = report
    paths = screenshot_sections(root / "out", tmp_path / "shots")
    assert len(paths) >= 5 and all(p.stat().st_size > 10_000 for p in paths)


if __name__ == "__main__":  # python -m tests.reliability.test_report_browser REPORT_DIR OUT
    for p in screenshot_sections(Path(sys.argv[1]).resolve(), Path(sys.argv[2])):
        print(p)
