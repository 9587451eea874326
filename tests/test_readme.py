"""The README's shell examples that are marked runnable run as written (issue 23).

A ```` ```bash ```` block preceded by the line ``<!-- runnable -->`` (an HTML comment: the
rendered README does not show it) is an example that is cheap and true today: this test
runs it with ``bash -e`` from an empty directory, with ``frog``, ``train-surrogate`` and
``python`` being this checkout's (so the example runs against the sources under test, not
an installed copy), and checks that every command exits 0 without a traceback or a
Python warning on stderr.  Examples that start the solver over many cases, train, or run
for minutes stay unmarked.  Mark a new example only when it takes seconds.
"""
from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MARKER = "<!-- runnable -->"


def runnable_blocks(text: str) -> list[tuple[int, str]]:
    """(line number, body) of every ```bash block right after a runnable marker (blank
    lines between them allowed); a marker before anything else is an error."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines):
        if line.strip() != MARKER:
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        if j >= len(lines) or lines[j].strip() != "```bash":
            raise AssertionError(f"README.md:{i + 1}: {MARKER} is not followed by a ```bash block")
        k = j + 1
        while k < len(lines) and lines[k].strip() != "```":
            k += 1
        out.append((j + 1, "\n".join(lines[j + 1:k]) + "\n"))
    return out


BLOCKS = runnable_blocks(README.read_text())


def test_the_readme_marks_its_cheap_examples():
    """The marked ones cover the commands that answer in seconds."""
    joined = "\n".join(body for _, body in BLOCKS)
    for command in ("frog --version", "frog static", "frog geometry", "frog predict", "frog life"):
        assert re.search(rf"^{re.escape(command)}\b", joined, re.M), command


@pytest.fixture(scope="module")
def shims(tmp_path_factory) -> Path:
    """``frog``, ``train-surrogate`` and ``python`` of this checkout, first on PATH."""
    bin_dir = tmp_path_factory.mktemp("bin")
    for name, target in (("frog", f'"{sys.executable}" -m reliability.cli "$@"'),
                         ("train-surrogate", f'"{sys.executable}" -m surrogate.cli "$@"'),
                         ("python", f'"{sys.executable}" "$@"')):
        path = bin_dir / name
        path.write_text(f"#!/bin/sh\nexec {target}\n")
        path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return bin_dir


#: Blocks that take most of a minute (each command a fresh process that builds a vehicle's
#: contact tables, or draws 10 million samples), whose command paths default-tier tests
#: run in process, cheaply: the slow tier runs them as written.
#: {first command of the block: those default-tier tests}
SLOW_BLOCKS = {
    "frog geometry": ("tests/highfidelity/test_contact_geometry.py::"
                      "test_frog_geometry_command_is_the_library_answer",),
    "frog life": ("tests/test_library.py::test_command_json_has_a_format_and_each_number_once",
                  "tests/reliability/test_failure_probability.py::test_frog_life_pf_method_json",
                  "tests/test_robustness_life.py::test_frog_life_reports_out_of_range_samples"),
}


def test_slow_blocks_have_their_default_tier_tests():
    """Each slow-tier block is a README block, and the tests named for its commands exist."""
    for command, tests in SLOW_BLOCKS.items():
        assert any(body.startswith(command) for _, body in BLOCKS), command
        for node in tests:
            path, name = node.split("::")
            assert re.search(rf"^def {name}\(", (ROOT / path).read_text(), re.M), node


def _block_param(line: int, body: str):
    slow = [pytest.mark.slow] if any(body.startswith(c) for c in SLOW_BLOCKS) else []
    return pytest.param(line, body, id=f"README.md:{line}", marks=slow)


@pytest.mark.parametrize("line, body", [_block_param(n, b) for n, b in BLOCKS])
def test_readme_example_runs(line, body, shims, tmp_path):
    env = {**os.environ, "PATH": f"{shims}{os.pathsep}{os.environ.get('PATH', '')}",
           "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "PYTHONWARNINGS": "default"}
    r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", body], capture_output=True,
                       text=True, cwd=tmp_path, env=env, timeout=900)
    assert r.returncode == 0, f"README.md:{line}\n{body}\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr and "Warning:" not in r.stderr, r.stderr[-3000:]


# --- links: every relative link and image of the README and docs/*.md resolves -------------

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _prose(text: str) -> str:
    """The text outside fenced code blocks and inline code (links there are not links)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors of a markdown file's headings: lower case, punctuation dropped
    (letters, digits, ``_``, ``-`` and spaces kept), spaces to ``-``, ``-N`` on repeats."""
    seen: dict[str, int] = {}
    out = set()
    for line in re.sub(r"^```.*?^```", "", text, flags=re.S | re.M).splitlines():
        m = re.match(r"#{1,6} (.*)", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def broken_links(path: Path) -> list[str]:
    """The relative links and images of ``path`` whose file or heading does not exist."""
    bad = []
    for target in LINK.findall(_prose(path.read_text())):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):      # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            bad.append(f"{path.relative_to(ROOT)}: {target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in heading_anchors(dest.read_text()):
            bad.append(f"{path.relative_to(ROOT)}: {target} (no such heading)")
    return bad


def test_heading_anchors_follow_github():
    """Checked against anchors GitHub renders for headings of this README."""
    text = "# A\n## `frog track` — the finite-element model\n## Tables (`--csv`)\n## A\n"
    assert heading_anchors(text) == {"a", "frog-track--the-finite-element-model",
                                     "tables---csv", "a-1"}


def test_readme_and_docs_links_resolve():
    files = [README, *sorted((ROOT / "docs").glob("*.md"))]
    bad = [b for f in files for b in broken_links(f)]
    assert not bad, "\n".join(bad)


def test_readme_headline_tables_are_the_reference_ones():
    """The tables the README's quick tour shows are rows of docs/commands.md's, so the two
    cannot drift apart."""
    m = re.search(r"^## The command line\n(.*?)^## ", README.read_text(), flags=re.S | re.M)
    assert m, "README has no '## The command line' section"
    reference = set((ROOT / "docs" / "commands.md").read_text().splitlines())
    rows = [line for line in m.group(1).splitlines() if line.startswith("|")]
    assert rows, "the quick tour shows no table"
    assert not [r for r in rows if r not in reference]
