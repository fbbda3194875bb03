"""Progress of a design on stderr: one line per step with its time, a tqdm bar where a step loops.

:func:`~.derivation.derive` and :func:`fmus.design.design` take a :class:`Progress`; the
default prints nothing, and ``orchestrate design`` passes a printing one unless
``--quiet``. Every step's time is kept in :attr:`Progress.steps`, so a caller (the benchmark
``benchmarks/design.py``) can name the slowest without parsing the text.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Iterable, Iterator, TextIO, TypeVar

from tqdm import tqdm

__all__ = ["Progress", "PREFIX"]

PREFIX = "design: "  # every line starts with it: "design: <step> ... <seconds> s"
T = TypeVar("T")


class Progress:
    """Prints each step when it starts and its time when it ends, on one line.

    Args:
        stream: where to print (stderr by default); ignored when not ``enabled``.
        enabled: False prints nothing (the times are still kept).
    """

    def __init__(self, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.steps: list[tuple[str, float]] = []

    @contextmanager
    def step(self, what: str) -> Iterator[None]:
        """Time the block as the step ``what``: ``design: what ... 0.12 s``."""
        if self.enabled:
            print(f"{PREFIX}{what} ...", end="", file=self.stream, flush=True)
        start = time.perf_counter()
        done = False
        try:
            yield
            done = True
        finally:
            seconds = time.perf_counter() - start
            self.steps.append((what, seconds))
            if self.enabled:  # a refusal's message follows on a line of its own
                print(f" {seconds:.2f} s" if done else f" stopped after {seconds:.2f} s", file=self.stream, flush=True)

    def loop(self, items: Iterable[T], what: str, total: int | None = None) -> Iterator[T]:
        """``items`` as one step ``what`` with a tqdm bar while it runs (the bar is cleared after)."""
        start = time.perf_counter()
        bar = tqdm(items, desc=f"{PREFIX}{what}", total=total, file=self.stream, leave=False,
                   disable=None if self.enabled else True, dynamic_ncols=True)  # None: off on a non-terminal
        count = 0
        for item in bar:
            count += 1
            yield item
        bar.close()
        seconds = time.perf_counter() - start
        self.steps.append((what, seconds))
        if self.enabled:
            print(f"{PREFIX}{what} ({count}) ... {seconds:.2f} s", file=self.stream, flush=True)

