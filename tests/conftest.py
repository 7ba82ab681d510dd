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

