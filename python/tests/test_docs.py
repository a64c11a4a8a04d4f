"""The Python blocks of README.md and docs/*.md run as written, from the repository's root (the
paths in them are relative to it), with matplotlib drawing off screen."""

import glob
import os

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DOCS = [os.path.join(ROOT, "README.md")] + sorted(glob.glob(os.path.join(ROOT, "docs", "*.md")))


def python_blocks(path):
    """(line, source) of every ```python block of one markdown file."""
    blocks, lines = [], open(path, encoding="utf-8").read().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].strip() == "```python":
            start, k = k + 1, k + 1
            body = []
            while not lines[k].strip().startswith("```"):
                body.append(lines[k])
                k += 1
            blocks.append((start + 1, "\n".join(body)))
        k += 1
    return blocks


BLOCKS = [(os.path.relpath(p, ROOT), line, src) for p in DOCS for line, src in python_blocks(p)]


def test_the_docs_have_python_blocks():
    names = {b[0] for b in BLOCKS}
    assert "README.md" in names and os.path.join("docs", "python.md") in names, names


@pytest.mark.parametrize("name,line,source", BLOCKS, ids=[f"{b[0]}:{b[1]}" for b in BLOCKS])
def test_python_block_runs_as_written(name, line, source, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    code = compile(source, f"{name}:{line}", "exec")
    exec(code, {"__name__": "__docs__"})


def test_block_reader_finds_every_block(tmp_path):
    path = tmp_path / "blocks.md"
    path.write_text("a\n```python\nx = 1\n```\n```\nnot python\n```\n```python\ny = 2\n```\n", encoding="utf-8")
    assert python_blocks(str(path)) == [(3, "x = 1"), (9, "y = 2")]
