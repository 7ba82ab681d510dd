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
    early (``LONGEST_FIRST``), such files keep a worker busy while another compiles."""
    import fcntl

    from vtolftc._jit import CACHE_FOLDER, is_compiled

    if not getattr(request.module, "COMPILED_LOOP", True) or CACHE_FOLDER is None or is_compiled():
        return
    shared = tmp_path_factory.getbasetemp().parent  # the same folder for every worker of this session
    if (shared / "vtolftc-compiled").exists():
        return
    with open(shared / "vtolftc-compile.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            if not (shared / "vtolftc-compiled").exists():
                # the loop itself, not another function of its module: ``is_compiled`` is true as soon as
                # any of them is on disk (a Python controller's loop, the batch engine)
                from vtolftc import simulate

                simulate(quiet("paper-b", "sim.t_final=1e-3"))
                (shared / "vtolftc-compiled").touch()
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


# The files whose tests take longest (measured 2026-12-24, warm cache: rotorpy 140 s, flight_twin 84 s, mutations
# 58 s, cli 47 s, own_controller 36 s; the whole suite 567 s of tests), in the order they are handed out:
# pytest-xdist's --dist loadfile gives files to the workers in collection order (with --no-loadscope-reorder in
# pyproject's addopts; by default it orders them by their number of tests), so the long ones go first and the
# short ones fill in behind them, not after them.
LONGEST_FIRST = (
    "test_cli.py",  # compiles the loop (the first to need it) while the next file, which needs none, runs
    "test_mutations.py",  # its subprocesses run with the JIT off: it works while the loop compiles
    "test_rotorpy.py",
    "test_flight_twin.py",
    "test_own_controller.py",
    "test_campaign.py",
    "test_flight.py",
    "test_reliability.py",
    "test_docs.py",
    "test_new_law.py",
    "test_hostile.py",
    "test_reading.py",
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each file keeps its order
