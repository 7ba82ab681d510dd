import numpy as np
import pytest

from vtolftc import load_scenario


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def quiet(name="paper-b", *extra):
    """A preset without faults or disturbance, short horizon, coarse step: fast to fly."""
    return load_scenario(
        name,
        ["faults.onset=1e3", "disturbance.kind='none'", "sim.dt=1e-4", "sim.control_dt=1e-4", *extra],
    )



@pytest.fixture(scope="module", autouse=True)
def _compiled_once(request, tmp_path_factory):
    """The simulation loop compiled by one test process at a time: under pytest-xdist the first worker
    compiles it into the on-disk cache while the others wait on a lock, then load it, rather than
    every worker compiling the same code at once on the same cores. A test file that never runs the
    compiled loop in this process says so (``COMPILED_LOOP = False``) and runs at once: handed out
    early (``LONGEST_FIRST``), such files keep a worker busy while another compiles. A file that flies
    the batch engine, in this process or in processes it starts (``COMPILED_BATCH = True``), has it
    compiled the same way first (15 s, which each process would otherwise spend at once)."""
    from vtolftc import simulate
    from vtolftc._jit import CACHE_FOLDER
    from vtolftc.sim.batch import simulate_batch

    if not getattr(request.module, "COMPILED_LOOP", True) or CACHE_FOLDER is None:
        return
    shared = tmp_path_factory.getbasetemp().parent  # the same folder for every worker of this session
    _once(shared, "sim.loop._run_loop_impl", lambda: simulate(quiet("paper-b", "sim.t_final=1e-3")))
    if getattr(request.module, "COMPILED_BATCH", False):
        _once(shared, "sim.loop.batch_segment", lambda: simulate_batch([(quiet("paper-b", "sim.t_final=1e-3"), "rftc")]))


def _once(shared, function, compile_it):
    """Compile ``function`` (``is_compiled``'s name) by calling ``compile_it``, in one worker at a time."""
    import fcntl

    from vtolftc._jit import is_compiled

    done = shared / f"vtolftc-compiled-{function}"
    if done.exists() or is_compiled(function):
        return
    with open(shared / f"vtolftc-compile-{function}.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            if not done.exists():
                compile_it()
                done.touch()
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


# The order the files are handed out in (pytest-xdist's --dist loadfile gives them to the workers in collection
# order, with --no-loadscope-reorder in pyproject's addopts; by default it orders them by their number of tests).
# On an empty cache the first worker spends 100-120 s compiling the loop in test_cli; the next files need no
# compiled loop (``COMPILED_LOOP = False``: the mutation check, the new-law copy, the docs, the house, and small
# files, 70-75 s of tests, then test_rotorpy's 75 s, which steps the law through the step API only) and keep the
# other worker busy meanwhile, rather than waiting on the lock or compiling the same functions a second time. Then
# the longest files (measured 2026-12-24, warm cache: cli 63 s, flight_twin 51 s, own_controller 31 s, flight 27 s,
# campaign 25 s of the suite's 8.3 minutes of CPU), so that the short ones fill in behind them, not after them.
LONGEST_FIRST = (
    "test_cli.py",
    "test_mutations.py",  # its subprocesses run with the JIT off
    "test_new_law.py",
    "test_docs.py",
    "test_house.py",
    "test_elementary.py",
    "test_conditions.py",
    "test_rotation.py",
    "test_references.py",
    "test_expressions.py",
    "test_rotorpy.py",
    "test_flight_twin.py",
    "test_own_controller.py",
    "test_flight.py",
    "test_campaign.py",
    "test_reliability.py",
    "test_hostile.py",
    "test_reading.py",
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each file keeps its order
