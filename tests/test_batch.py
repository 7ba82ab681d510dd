"""The batch engine: every run of a batch is simulate's run, to the last bit of its metrics."""

import numpy as np
import pytest

from vtolftc import ConfigError, load_scenario, simulate
from vtolftc.errors import ConfigTypeError
from vtolftc.sim.batch import simulate_batch

COMPILED_BATCH = True  # flies the batch engine (conftest._compiled_once)

TIMING = {"wall_time_s", "steps_per_s", "compile_time_s"}


def _same(a: dict, b: dict) -> list[str]:
    def eq(x, y):
        if isinstance(x, float) and isinstance(y, float) and x != x and y != y:
            return True
        return x == y

    return [k for k in a if k not in TIMING and not eq(a[k], b[k])]


def test_each_run_of_a_mixed_batch_is_simulates_run_bit_for_bit():
    """Rotor faults on and off (and a held rotor), five controllers, other onsets, horizons and time
    steps, a run that ends early, in one batch; one run keeps its whole series."""
    runs = [
        (load_scenario("quad-rotor-fault", ["sim.t_final=22"]), "rftc"),
        (load_scenario("practical-b", ["sim.t_final=33", "faults.onset=12"]), "baseline"),
        (load_scenario("crazyflie-fault", ["faults.rotor_onset=[3,3,3,3]", "sim.t_final=8"]), "pid"),
        (load_scenario("hummingbird-fault", ["sim.t_final=12", "sim.dt=5e-4"]), "se3"),
        (
            load_scenario(
                "airframe-fault",
                ["faults.rotor_mode=['ok','hold','ok','ok']", "faults.rotor_onset=[5,5,5,5]", "sim.t_final=9"],
            ),
            "indi",
        ),  # fmt: skip
        (load_scenario("quad-rotor-fault", ["initial.position=[4,0,5]"]), "rftc"),  # leaves the position limit
    ]
    batch = simulate_batch(runs, keep_series=[1])
    for (scn, name), got in zip(runs, batch, strict=True):
        ref = simulate(scn, name)
        assert got.status == ref.status and got.steps == ref.steps
        assert _same(got.metrics(), ref.metrics()) == []
        assert np.array_equal(got.stats, ref.stats, equal_nan=True)
        assert np.array_equal(got.log, ref.log[-got.log.shape[0] :])  # the tail it keeps is the run's
    assert batch[5].status.label == "position_error_limit"
    assert np.array_equal(batch[1].log, simulate(*runs[1]).log)  # kept whole


def test_one_thread_and_all_threads_give_the_same_runs():
    runs = [(load_scenario("practical-b", ["sim.t_final=3", f"faults.onset={1 + 0.1 * i}"]), "rftc") for i in range(5)]
    one = simulate_batch(runs, threads=1)
    all_ = simulate_batch(runs)
    for a, b in zip(one, all_, strict=True):
        assert np.array_equal(a.stats, b.stats, equal_nan=True) and np.array_equal(a.log, b.log)


def test_a_stop_request_ends_every_run_as_interrupted_with_its_data():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 2

    res = simulate_batch([(load_scenario("practical-b"), "rftc")] * 2, stop=stop)
    assert all(r.status.label == "interrupted" and 0 < r.t_end < 60 for r in res)


def test_bad_batches_are_named():
    with pytest.raises(ConfigTypeError, match="runs"):
        simulate_batch([])
    with pytest.raises(ConfigTypeError, match=r"runs\[0\]"):
        simulate_batch(["practical-b"])
    with pytest.raises(ConfigError, match="--controller"):
        simulate_batch([("practical-b", "nope")])
    with pytest.raises(ConfigError, match="keep_series"):
        simulate_batch([("practical-b", "rftc")], keep_series=[3])
    with pytest.raises(ConfigTypeError, match="threads"):
        simulate_batch([("practical-b", "rftc")], threads=0)
