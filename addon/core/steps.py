# SPDX-License-Identifier: GPL-3.0-or-later
"""Long work as generators: each ``next`` does a step and yields (done,
total); the result is the generator's return value. A modal operator steps
one per event; everything else runs them to the end here."""
from __future__ import annotations

from typing import Callable, Generator, Optional, TypeVar

T = TypeVar("T")


def run_to_end(steps: Generator[tuple[int, int], None, T],
               progress: Optional[Callable[[int, int], None]] = None) -> T:
    """Every step of ``steps``, ``progress(done, total)`` after each; the result."""
    while True:
        try:
            done, total = next(steps)
        except StopIteration as finished:
            return finished.value
        if progress is not None:
            progress(done, total)
