"""Shared pytest setup: the hypothesis settings profiles.

``ci`` (the default) keeps the property suites fast enough for every CI run;
``thorough`` runs many more examples, by hand::

    HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_properties.py

Tests that set ``max_examples`` themselves keep their own count.
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

_COMMON = {
    "deadline": None,
    "print_blob": True,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
settings.register_profile("ci", max_examples=40, **_COMMON)
settings.register_profile("thorough", max_examples=2000, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def _restore_environment() -> Iterator[None]:
    """Gives each test back the environment it started with.

    distributed's LocalCluster writes its workers' settings into the parent's
    os.environ (OMP_NUM_THREADS=1, MKL_NUM_THREADS=1, OPENBLAS_NUM_THREADS=1,
    MALLOC_TRIM_THRESHOLD_=65536, PYTHONHASHSEED, ...) and leaves them there:
    every later subprocess of the suite, such as the interrupt test's child,
    would inherit them instead of the user's environment.
    """
    saved = dict(os.environ)
    yield
    if dict(os.environ) != saved:
        os.environ.clear()
        os.environ.update(saved)
