"""The examples in the docstrings run and give what they show."""

from __future__ import annotations

import doctest

import pytest

import ivexpm
import ivexpm._enclose
import ivexpm._progress
import ivexpm._validate
import ivexpm.blocks
import ivexpm.design
import ivexpm.envelope
import ivexpm.exponential
import ivexpm.inputs
import ivexpm.matrix
import ivexpm.models
import ivexpm.outputs
import ivexpm.paving
import ivexpm.plot
import ivexpm.sampling
import ivexpm.simulation
import ivexpm.suspension_design
import ivexpm.tight
import ivexpm.tube
import ivexpm.verdict

MODULES = [
    ivexpm,
    ivexpm.matrix,
    ivexpm.exponential,
    ivexpm._enclose,
    ivexpm._validate,
    ivexpm._progress,
    ivexpm.blocks,
    ivexpm.envelope,
    ivexpm.inputs,
    ivexpm.design,
    ivexpm.models,
    ivexpm.outputs,
    ivexpm.paving,
    ivexpm.plot,
    ivexpm.sampling,
    ivexpm.simulation,
    ivexpm.suspension_design,
    ivexpm.tight,
    ivexpm.tube,
    ivexpm.verdict,
]


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_docstring_examples(module: object) -> None:
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)  # type: ignore[arg-type]
    assert result.attempted > 0 and result.failed == 0
