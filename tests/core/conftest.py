# SPDX-License-Identifier: GPL-3.0-or-later
"""The core tests run cheapest first, so that a mutant (./sdf mutate core,
which stops at the first failure) usually dies in a fraction of a second."""
from __future__ import annotations

# tests that interpret degree-10 to 12 kernels on the CPU: seconds each
_EXPENSIVE = ("exact_step", "safe_estimators", "values_gradients")


def pytest_collection_modifyitems(items):
    here = __file__.rsplit("/", 1)[0]
    items.sort(key=lambda item: str(item.path).startswith(here) and any(name in item.name for name in _EXPENSIVE))
