"""The examples in the docstrings run and give what they show."""

from __future__ import annotations

import doctest

import pytest

import ivexpm
import ivexpm.exponential
import ivexpm.matrix


@pytest.mark.parametrize("module", [ivexpm, ivexpm.matrix, ivexpm.exponential])
def test_docstring_examples(module: object) -> None:
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)  # type: ignore[arg-type]
    assert result.attempted > 0 and result.failed == 0
