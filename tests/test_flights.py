"""Runs flown at once on threads (vtolftc.studies.flights): the loop releases the GIL, every run is
the one flown alone to the bit, the order of what is said and returned is the jobs', a stop starts no
further run."""

import sys
import threading
import time

import numpy as np
import pytest

from vtolftc import load_scenario
from vtolftc.base import records as L
from vtolftc.scenario.config import log_rows
from vtolftc.sim.loop import init_loop, run_loop
from vtolftc.sim.packing import pack_run
from vtolftc.studies.compare import compare
from vtolftc.studies.flights import fly_each


def test_the_loop_lets_other_threads_run_while_it_flies():
    scn = load_scenario("practical-a").with_controller("rftc")
    run = pack_run(scn, "rftc")
    log, stats, lp = np.zeros((log_rows(scn.sim), L.N_LOG)), np.zeros(L.N_STAT), np.zeros(L.N_LOOP)
    init_loop(lp, stats, run.ref)
    args = run.loop_args(log, stats, lp)
    run_loop(*args, 2)  # loaded (or compiled) before the count
    count, done = [0], threading.Event()

    def spin():
        while not done.is_set():
            count[0] += 1

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1.0)  # this thread keeps the GIL from here to the call (it does not wait on anything)
    try:
        other = threading.Thread(target=spin)
        other.start()
        time.sleep(0.01)
        before = count[0]
        run_loop(*args, run.n_steps + 1)  # one call, the whole flight (about 0.1 s)
        during = count[0] - before
        done.set()
        other.join()
    finally:
        sys.setswitchinterval(interval)
    assert int(lp[L.LOOP_STATUS]) == L.EXIT_COMPLETED
    assert during > 1000  # holding the GIL, the other thread could not have counted at all


def test_jobs_are_begun_in_order_at_most_threads_at_once_and_a_stop_begins_no_more():
    flying, most, lock = [0], [0], threading.Lock()
    begun = []

    def fly(job):
        with lock:
            flying[0] += 1
            most[0] = max(most[0], flying[0])
        time.sleep(0.02 * (3 - job % 3))
        with lock:
            flying[0] -= 1
        return job * job

    out = list(fly_each(list(range(7)), fly, 3, started=lambda i, job: begun.append(job)))
    assert begun == list(range(7)) and most[0] == 3
    assert sorted((job, r) for _, job, r in out) == [(j, j * j) for j in range(7)]
    stopped = []
    for _, job, _ in fly_each(list(range(7)), fly, 2, stop=lambda: bool(stopped)):
        stopped.append(job)
    assert len(stopped) == 2  # the two flying when the stop came; none begun after


def test_a_failing_job_raises_after_the_others_flying_have_ended():
    ended = []

    def fly(job):
        if job == 0:
            raise ValueError("job 0")
        time.sleep(0.05)
        ended.append(job)
        return job

    with pytest.raises(ValueError, match="job 0"):
        list(fly_each([0, 1], fly, 2))
    assert ended == [1]


def test_a_compare_on_two_threads_is_the_compare_on_one_to_the_bit(tmp_path):
    scn = load_scenario("hexa-fault", ["sim.t_final=12.0"])
    laws = ["rftc", "se3", "pid", "l1", "ftc"]
    one = compare(scn, laws, tmp_path / "one", progress=lambda line: None, plots=False, threads=1)
    said = []
    two = compare(scn, laws, tmp_path / "two", progress=said.append, plots=False, threads=2)
    assert list(two.runs) == laws
    for law in laws:
        assert np.array_equal(one.runs[law].log, two.runs[law].log), law
        assert np.array_equal(one.runs[law].stats, two.runs[law].stats, equal_nan=True), law
    assert [line for line in said if line.startswith("[")] == [f"[{i}/5] hexa-fault with {law} ..." for i, law in
                                                              enumerate(laws, 1)]  # fmt: skip
    assert sorted(line.split()[0] for line in said if not line.startswith("[")) == sorted(f"[{i}/5]" for i in range(1, 6))


class _Hover:
    """A Python controller: the hover thrust, no torque."""

    name = "hover"

    def __init__(self, scenario):
        v = scenario.model_vehicle()
        self.thrust = v.mass * v.gravity

    def step(self, t, state, sp):
        from vtolftc import Command

        return Command.wrench(self.thrust, [0.0, 0.0, 0.0])


def test_a_compare_with_a_python_controller_flies_one_run_at_a_time(tmp_path):
    scn = load_scenario("airframe-fault", ["sim.t_final=2.0"])
    said = []
    out = compare(scn, ["rftc", _Hover(scn), "se3"], tmp_path, progress=said.append, plots=False, threads=2)
    assert list(out.runs) == ["rftc", "hover", "se3"]
    assert [line.split()[0] for line in said if "[" in line.split()[0]] == ["[1/3]", "[1/3]", "[2/3]", "[2/3]", "[3/3]",
                                                                           "[3/3]"]  # fmt: skip
