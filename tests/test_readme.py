"""The README's Python examples run as written, each on its own, and the values
their comments quote are the values they print (issue 21, item 11).

A reader copies one block, not the whole page: each block runs in a fresh
namespace. A comment that quotes a result (``# 'outer / inner width: ...'`` or
``# Interval(0.67171..., ...)``, with ``...`` for the digits left out) is
checked against the repr of the statement's value when it runs.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import matplotlib
import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
# A comment quoting a value: a string's repr, or an Interval's.
QUOTED = re.compile(r"#\s*('.*'|Interval\(.*\))\s*$")


def test_readme_has_examples() -> None:
    assert len(BLOCKS) >= 4


def quoted_pattern(comment: str) -> re.Pattern[str]:
    """The repr a quoting comment allows: its text, with ``...`` for any digits."""
    return re.compile(".*?".join(re.escape(part) for part in comment.split("...")) + "$")


def test_quoted_pattern() -> None:
    assert quoted_pattern("Interval(0.67171..., 0.8...)").match("Interval(0.671712, 0.821)")
    assert not quoted_pattern("'worst 1.0020, median 1.0000 (...)'").match(
        "'worst 1.0019, median 1.0003 (6 of 7)'"
    )


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=lambda i: f"block{i + 1}")
def test_readme_block_runs_alone(
    index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)  # the examples write snap.csv, snap.png, paving.*
    block = BLOCKS[index]
    lines = block.splitlines()
    namespace: dict[str, object] = {"__name__": "__readme__"}
    checked = 0
    for statement in ast.parse(block).body:
        code = ast.Module(body=[statement], type_ignores=[])
        quoted = QUOTED.search(lines[statement.end_lineno - 1])  # type: ignore[operator]
        if isinstance(statement, ast.Expr) and quoted:
            value = eval(compile(ast.Expression(statement.value), str(README), "eval"), namespace)
            got = repr(value)
            assert quoted_pattern(quoted.group(1)).match(got), (quoted.group(1), got)
            checked += 1
        else:
            exec(compile(code, str(README), "exec"), namespace)  # noqa: S102
    if "snap.csv" in block:
        assert (tmp_path / "snap.csv").exists() and (tmp_path / "snap.png").exists()
    if index == 0:
        assert checked >= 1  # the Interval the first block quotes
