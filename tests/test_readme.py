"""Every example output in the README is one the code prints today (issue 17, item 7; issue 29).

The README's command-line quick start (the block after ``<!-- cli quick start``) is read as a
session: ``$ bssrdf-ref ...`` lines are run through :func:`bssrdf_ref.cli.main` in a fresh
directory, in order, and the lines under each are what it must print. ``...`` alone stands for
any lines, ``...`` inside a line for any text (timings, Monte Carlo figures that depend on the
machine's arithmetic); every other number is compared at a relative tolerance of 1e-6, never as
text to the last digit. The commands that trace are slow (the target run takes tens of seconds),
so the whole session is a slow test; the others run in the default suite.

The Python quick start (the block after ``<!-- python quick start``) is run as it stands, and
what it prints is held to the block after it the same way.
"""

import math
import re
import shlex
from pathlib import Path

import pytest

from bssrdf_ref.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"
NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _block_after(marker: str, fence: str = "```") -> str:
    """The fenced block that follows the README's ``<!-- MARKER`` comment."""
    text = README.read_text(encoding="utf-8")
    after = text.split(f"<!-- {marker}", 1)[1].split("-->\n", 1)[1]
    assert after.startswith(fence + "\n"), f"the README's {marker} is not followed by a {fence} block"
    return after[len(fence) + 1:].split("\n```", 1)[0]


def python_quick_start() -> tuple[str, list[str]]:
    """(code, the lines it prints) of the README's Python quick start."""
    code = _block_after("python quick start", "```python")
    text = README.read_text(encoding="utf-8").split("<!-- python quick start", 1)[1]
    printed = text.split("```python\n", 1)[1].split("\n```", 1)[1].split("```\n", 1)[1].split("\n```", 1)[0]
    return code, printed.splitlines()


def session() -> list[tuple[list[str], list[str]]]:
    """(argv, expected lines) of each command of the README's command-line quick start."""
    block = _block_after("cli quick start")
    out = []
    for line in block.splitlines():
        if line.startswith("$ bssrdf-ref "):
            out.append((shlex.split(line[len("$ bssrdf-ref "):]), []))
        else:
            out[-1][1].append(line)
    return out


def _pattern(expected: str):
    """(regex, expected numbers) of one line: '...' matches any text, each number any number."""
    parts, numbers = [], []
    for k, piece in enumerate(expected.split("...")):
        if k:
            parts.append(".*?")
        pos = 0
        for m in re.finditer(NUMBER, piece):
            parts.append(re.escape(piece[pos:m.start()]))
            parts.append(f"({NUMBER})")
            numbers.append(float(m.group()))
            pos = m.end()
        parts.append(re.escape(piece[pos:]))
    return re.compile("".join(parts)), numbers


def _line_matches(expected: str, got: str) -> bool:
    rx, numbers = _pattern(expected)
    m = rx.fullmatch(got)
    if m is None:
        return False
    return all(math.isclose(float(g), e, rel_tol=1e-6, abs_tol=1e-12) for g, e in zip(m.groups(), numbers))


def _lines_match(expected: list[str], got: list[str]) -> bool:
    if not expected:
        return not got
    if expected[0] == "...":
        return any(_lines_match(expected[1:], got[k:]) for k in range(len(got) + 1))
    return bool(got) and _line_matches(expected[0], got[0]) and _lines_match(expected[1:], got[1:])


def _traces(argv) -> bool:
    return argv[0] == "trace" or "--run" in argv


def _check(argv, expected, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, err
    got = out.splitlines()
    assert _lines_match(expected, got), ("$ bssrdf-ref " + " ".join(argv) + "\nexpected:\n" + "\n".join(expected)
                                         + "\nprinted:\n" + "\n".join(got))


def test_the_session_is_read():
    cmds = session()
    assert len(cmds) >= 5 and any(_traces(a) for a, _ in cmds) and any(not _traces(a) for a, _ in cmds)
    assert _line_matches("target met: ... (65 met, 0 flagged)", "target met: 1% (65 met, 0 flagged)")
    assert not _line_matches("target met: ... (65 met, 0 flagged)", "stopped: 1% (64 met, 1 flagged)")
    assert not _line_matches("0.0,0.0,0.0931", "0.0,0.0,0.0932")


def test_the_examples_that_do_not_trace(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for argv, expected in session():
        if not _traces(argv):
            _check(argv, expected, capsys)


def test_the_python_quick_start(tmp_path, monkeypatch, capsys):
    """Five lines, run as they stand; they print what the README shows."""
    code, expected = python_quick_start()
    assert len(code.splitlines()) == 5 and expected
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md (python quick start)", "exec"), {})
    got = capsys.readouterr().out.splitlines()
    assert _lines_match(expected, got), "expected:\n" + "\n".join(expected) + "\nprinted:\n" + "\n".join(got)


@pytest.mark.slow
def test_the_whole_session(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for argv, expected in session():
        _check(argv, expected, capsys)
