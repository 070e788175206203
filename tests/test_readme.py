"""Every code example and command in README.md runs as written.

Each fenced block is one test case, run in README order in one working copy of the checkout (a fresh clone
as far as the README can tell: sources, the FMUs and systems in build/fmus, the CWRU records at
../shared/data/cwru when this machine has them). `python` blocks run in Python, `sh` blocks in bash with
-e, with this environment's `ambex` on PATH (an activated venv) and `.venv` pointing at it. A block
preceded by `<!-- not-run: reason -->` is skipped with that reason; any other language, or an indented
code block, is a failure: the README would show something nobody checked.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import ambex

CHECKOUT = Path(ambex.__file__).resolve().parents[2]
README = CHECKOUT / "README.md"
BASH = ["bash", "-e", "-o", "pipefail", "-s"]
# Python blocks run as a script file, the way a user saves an example (and so that multiprocessing's spawn,
# which re-imports the main module, finds it); shell blocks from standard input.
RUNNERS = {"python": [sys.executable], "py": [sys.executable], "sh": BASH, "bash": BASH, "shell": BASH}
NOT_RUN = re.compile(r"<!--\s*not-run:\s*(?P<why>.*?)\s*-->")
FENCE = re.compile(r"^```(?P<lang>[\w-]*)\s*$")
SKIP = shutil.ignore_patterns(".git", ".venv", "venv", "build", "out", "ambex-run", "__pycache__", "*.egg-info",
                              ".pytest_cache", "*.pyc", "dist")


@dataclass
class Block:
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    not_run: str | None

    @property
    def id(self) -> str:
        return f"line{self.line}-{self.lang or 'plain'}"


def readme_blocks(text: str) -> tuple[list[Block], list[int]]:
    """The fenced blocks of `text`, and the lines of indented code blocks outside lists (which it forbids)."""
    lines = text.splitlines()
    blocks, indented = [], []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m:
            start = i
            i += 1
            while i < len(lines) and lines[i].rstrip() != "```":
                i += 1
            prev = next((lines[j] for j in range(start - 1, -1, -1) if lines[j].strip()), "")
            marker = NOT_RUN.search(prev)
            blocks.append(Block(start + 1, m["lang"], "\n".join(lines[start + 1:i]) + "\n",
                                marker["why"] if marker else None))
        elif (lines[i].startswith("    ") and lines[i].strip() and i > 0 and not lines[i - 1].strip()
              and not _in_list(lines, i)):
            indented.append(i + 1)
        i += 1
    return blocks, indented


def _in_list(lines: list[str], i: int) -> bool:
    """Whether line i continues a list item (an indented paragraph of a bullet, not a code block)."""
    for j in range(i - 1, -1, -1):
        if lines[j].strip() and not lines[j].startswith("    "):
            return bool(re.match(r"\s*([-*+]|\d+\.)\s", lines[j])) or lines[j].startswith("  ")
    return False


BLOCKS, INDENTED = readme_blocks(README.read_text())


def test_the_readme_has_no_unchecked_code():
    assert INDENTED == [], f"README.md lines {INDENTED}: indented code blocks; use a fenced ```sh or ```python block"
    for b in BLOCKS:
        if b.not_run is not None:
            assert b.not_run, f"README.md line {b.line}: <!-- not-run: --> needs a reason"
        else:
            assert b.lang in RUNNERS, (f"README.md line {b.line}: a ```{b.lang} block is neither run nor marked "
                                       f"<!-- not-run: why -->")


def test_the_block_parser_sees_markers_languages_and_indented_code():
    blocks, indented = readme_blocks("text\n\n<!-- not-run: because -->\n```sh\nrm -rf /\n```\n\n```python\n"
                                     "print(1)\n```\n\n    indented\n\n- item\n\n    continued\n")
    assert [(b.line, b.lang, b.code, b.not_run) for b in blocks] == [(4, "sh", "rm -rf /\n", "because"),
                                                                       (8, "python", "print(1)\n", None)]
    assert indented == [12]


@pytest.fixture(scope="module")
def clone(tmp_path_factory, fmu_dir):
    """A copy of the checkout with build/fmus current, laid out as the README assumes, and its environment."""
    from ambex.bearing import build
    from ambex.bearing.systems import write_default_ssp, write_split_ssp

    root = tmp_path_factory.mktemp("readme")
    work = root / "ambex"
    shutil.copytree(CHECKOUT, work, ignore=SKIP)
    fmus = work / "build" / "fmus"
    shutil.copytree(fmu_dir, fmus, ignore=shutil.ignore_patterns("*.ssp", ".*"))
    import warnings
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*unit 'N/m1\.5'")
        write_default_ssp(fmus)
        write_split_ssp(fmus)
    # The FMUs were built from the same sources this copy holds: the stamp says so, and `ambex run default`
    # and `ambex paper` use them as they are.
    (fmus / build.STAMP).write_text(build.source_digest())
    (work / ".venv").symlink_to(sys.prefix)
    cwru = _cwru_dir()
    if cwru is not None:
        (root / "shared" / "data").mkdir(parents=True)
        (root / "shared" / "data" / "cwru").symlink_to(cwru)
    env = {k: v for k, v in os.environ.items() if k not in ("AMBEX_CWRU_DIR", "VIRTUAL_ENV")}
    # The copy's sources come first, so that `ambex` finds its checkout (build/fmus) in the copy.
    env["PYTHONPATH"] = os.pathsep.join([str(work / "harness"), str(work / "fmu_src")])
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '/usr/bin:/bin')}"
    env["MPLBACKEND"] = "Agg"
    return work, env, cwru is not None


def _cwru_dir() -> Path | None:
    """As the diagnosis tests look for the records: $AMBEX_CWRU_DIR, else ../shared/data/cwru."""
    env = os.environ.get("AMBEX_CWRU_DIR")
    for d in ([Path(env)] if env else []) + [CHECKOUT.parent / "shared" / "data" / "cwru"]:
        if (d / "106_1.mat").is_file():
            return d.resolve()
    return None


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_readme_block_runs(block, clone):
    work, env, have_cwru = clone
    if block.not_run is not None:
        pytest.skip(f"README.md line {block.line}, marked not run: {block.not_run}")
    if "shared/data/cwru" in block.code and not have_cwru:
        pytest.skip("the CWRU records are not on this machine (set AMBEX_CWRU_DIR, see the README)")
    command, stdin = list(RUNNERS[block.lang]), block.code
    if block.lang in ("python", "py"):
        script = work / f"readme_{block.id}.py"
        script.write_text(block.code)
        command, stdin = command + [str(script)], None
    proc = subprocess.run(command, input=stdin, cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (f"README.md line {block.line} ({block.lang}) failed with exit status "
                                  f"{proc.returncode}:\n{block.code}\n--- stdout\n{proc.stdout[-3000:]}\n"
                                  f"--- stderr\n{proc.stderr[-3000:]}")
