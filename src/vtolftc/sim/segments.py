"""Flying in segments: the one driver of ``simulate`` and ``simulate_batch``.

The compiled loop returns to Python every segment with its whole state kept, so that a stop
request (Ctrl-C, SIGTERM, a caller's) is seen within about a segment and progress can be shown;
a run flown in any number of segments is bit for bit the run flown in one.
"""

from __future__ import annotations

import time
from collections.abc import Callable

FIRST_SEGMENT_STEPS = 256  # after the first call (one step: it loads or compiles the loop)


def fly_in_segments(
    advance: Callable[[int], None],
    running: Callable[[], bool],
    interrupt: Callable[[], None],
    *,
    seconds: float,
    segment_steps: int | None = None,
    stop: Callable[[], bool] | None = None,
    after: Callable[[], None] | None = None,
) -> tuple[float, float]:
    """Call ``advance(steps)`` while ``running()``, each segment aiming at ``seconds`` of wall time.

    The first call advances one step and is timed apart: it loads (or compiles) the loop.
    ``segment_steps`` fixes the segment instead of adapting it. Before each segment, ``stop()``
    returning True calls ``interrupt()`` (which marks what is running as interrupted); after each,
    ``after()`` (progress). Returns (wall time of the segments after the first [s], the first's [s]).
    """
    t0 = time.perf_counter()
    first_s = 0.0
    seg = 1
    first = True
    while running():
        if stop is not None and stop():
            interrupt()
        ts = time.perf_counter()
        advance(seg)
        took = time.perf_counter() - ts
        if first:
            first_s, first = took, False
            seg = segment_steps or FIRST_SEGMENT_STEPS
        elif segment_steps is None and took > 0.0:
            seg = int(min(max(seg * seconds / took, FIRST_SEGMENT_STEPS), 4 * seg))
        if after is not None:
            after()
    return time.perf_counter() - t0 - first_s, first_s
