"""Several runs at once, on threads: the compiled loop releases the GIL while it flies (``_jit.releasing``),
so ``reproduce`` and ``compare`` fly their runs on every core the process may use, each run the same
to the bit as flown alone (its arrays are its own; tests/test_flights.py)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from .._jit import is_compiled


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def fly_each(jobs: Sequence, fly: Callable, threads: int, stop=None, started: Callable | None = None) -> Iterator:
    """``(i, job, fly(job))`` for each of ``jobs`` as it ends, at most ``threads`` flying at once.

    ``started(i, job)`` is called in the caller's thread as each job begins, in the jobs' order. Once
    ``stop()`` is true no further job begins (the ones flying end at their next segment, as the stop
    tells them). An exception of ``fly`` is raised here, after the jobs flying have ended. With one
    thread the jobs fly in the caller's thread, one after the other (a signal handler then sees the
    compile of a first run as its own: ``cli.StopFlag``)."""
    n = max(1, min(threads, len(jobs)))
    if n == 1:
        for i, job in enumerate(jobs):
            if stop is not None and stop():
                return
            if started is not None:
                started(i, job)
            yield i, job, fly(job)
        return
    queue = iter(enumerate(jobs))
    with ThreadPoolExecutor(n, thread_name_prefix="vtolftc-run") as pool:
        flying = {}

        def begin() -> None:
            if stop is not None and stop():
                return
            for i, job in queue:
                if started is not None:
                    started(i, job)
                flying[pool.submit(fly, job)] = (i, job)
                return

        for _ in range(n):
            begin()
        while flying:
            done, _ = wait(flying, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda f: flying[f][0]):
                i, job = flying.pop(future)
                yield i, job, future.result()
                begin()


def fly_runs(count: int, fly: Callable, threads: int | None, stop=None, started=None, bar=None) -> Iterator:
    """``(i, fly(i, progress))`` for runs 0 to ``count`` - 1 as each ends (``fly_each``): ``threads`` at
    once (None: every core), after run 0 alone in the caller's thread where the loop is not compiled
    yet (it compiles it; Ctrl-C then exits at once). ``started(i)`` as run i begins; ``progress`` is
    ``bar(i)`` for a run flown alone (a terminal's progress line: one at a time), else None; its
    ``done()`` is called when the run ends."""
    width = cores() if threads is None else threads
    first = min(count, 0 if is_compiled() else 1)
    for todo, w in ((range(first), 1), (range(first, count), width)):
        alone = min(w, len(todo)) <= 1

        def one(i, alone=alone):
            progress = bar(i) if alone and bar is not None else None
            try:
                return fly(i, progress)
            finally:
                if progress is not None:
                    progress.done()

        for _, i, result in fly_each(list(todo), one, w, stop, None if started is None else lambda _, i: started(i)):
            yield i, result
