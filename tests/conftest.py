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


def pytest_configure(config):
    """With several workers (pytest-xdist), compile the simulation loop and the laws' step once, here,
    before the workers start: each worker then loads it from the on-disk cache instead of compiling
    it again at the same time as the other (about 30 s of a core each)."""
    if hasattr(config, "workerinput"):
        return  # a worker
    try:
        workers = config.getoption("numprocesses")
    except ValueError:  # pytest-xdist not installed
        return
    if not workers:
        return
    from vtolftc import Controller, simulate

    scn = load_scenario("quad-rotor-fault", ["sim.t_final=0.01"])
    simulate(scn, "rftc")
    c = Controller(scn, "rftc")
    c.step(0.0, c.initial_state())
