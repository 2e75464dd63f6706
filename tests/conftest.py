"""Shared pytest setup: the hypothesis settings profiles.

``ci`` (the default) keeps the property suites fast enough for every CI run;
``thorough`` runs many more examples, by hand::

    HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_properties.py

Tests that set ``max_examples`` themselves keep their own count.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_COMMON = {
    "deadline": None,
    "print_blob": True,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
settings.register_profile("ci", max_examples=40, **_COMMON)
settings.register_profile("thorough", max_examples=2000, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
