"""Mutation check: each change to the law below must make the tests named beside it fail.

A mutation no test notices is a missing test. (Not listed: clipping the allocator's thrust to
[4 f_min, 4 f_max] before sharing it out is an equivalent mutant: the rotors' final clip gives the
same thrusts, cut flag and unallocated wrench without it.) Each case copies the package, applies one change
to its source (the text must be found exactly once, so the list follows the code), and runs the
named tests on the copy in a process of its own (forked from one that imported what every copy shares,
``SERVER``: one per core up to four, one at a time under pytest-xdist); the unmutated copy must pass the
same tests the same way, so a failure is the mutation's and not the harness's, and a mutant counts as
caught only when a test fails on an assertion (not on an error of the harness or the mode).

No copy compiles anything: each runs its tests with numba's JIT off (``NUMBA_DISABLE_JIT=1``), the
same source executed by Python (a cold compile is 20-30 s a copy; the tests named here take well
under a second to about ten seconds each that way). A mutant whose test would fail only because
Python and compiled code differ is not counted: the unmutated copy runs the same way and must pass.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COMPILED_LOOP = False  # its copies run with the JIT off in subprocesses (conftest._compiled_once)
LAW = "tests/test_law.py"
SAFE = "tests/test_safeguards.py"

# (name, file under src/vtolftc, text, replacement, tests that must fail)
MUTATIONS = [
    (
        "Gamma_2 := 0 in (26)",
        "control/rftc.py",
        "    g2 = abs(ratio)\n",
        "    g2 = 0.0 * abs(ratio)\n",
        [f"{LAW}::test_compiled_torque_matches_numpy_transcription[stop]"],
    ),
    (
        "finite-difference second derivative := 0",
        "control/rftc.py",
        "d2 = (d1 - cs[CS_GCD_PREV + i]) / h if n_seen >= 2.0 else 0.0",
        "d2 = 0.0",
        [f"{LAW}::test_finite_difference_estimates_are_exact_on_a_quadratic_command"],
    ),
    (
        "sign of the filter mode's acceleration flipped",
        "control/rftc.py",
        "out2[1, i] = wn * wn * (u_mid - z1) - 2.0 * zeta * wn * z2",
        "out2[1, i] = -(wn * wn * (u_mid - z1) - 2.0 * zeta * wn * z2)",
        [f"{LAW}::test_derivative_filter_estimates_the_rate_and_acceleration_of_a_slow_command"],
    ),
    (
        "psi of (21) := psi_r",
        "control/rftc.py",
        "        psi_21 = cs[CS_CMD + 4] if cs[CS_INIT] > 0.0 else gam[2]\n",
        "        psi_21 = psi_r\n",
        [f"{LAW}::test_filtered_command_extraction_uses_the_filters_yaw_not_the_reference"],
    ),
    (
        "barrier-saturation rate := 0",
        "control/rftc.py",
        "        the_d = sg * sat * k_th_d\n",
        "        the_d = 0.0\n",
        [f"{LAW}::test_compiled_torque_matches_numpy_transcription[saturate]"],
    ),
    (
        "yaw wrap removed",
        "control/rftc.py",
        "wrap_angle(gam[2] - gc[2]))",
        "(gam[2] - gc[2]))",
        [f"{LAW}::test_compiled_torque_matches_numpy_transcription[stop]"],
    ),
    # the safeguards of every law and stage
    (
        "pid anti-windup removed",
        "control/pid.py",
        "    if not limited:  # anti-windup: no integration while the thrust vector is limited\n",
        "    if True:\n",
        [f"{SAFE}::test_pid_does_not_integrate_while_its_thrust_vector_is_tilt_limited"],
    ),
    (
        "pid tilt limit removed",
        "control/pid.py",
        "    if hxy > hmax:\n",
        "    if False:\n",
        [f"{SAFE}::test_pid_never_commands_a_tilt_beyond_its_limit"],
    ),
    (
        "position integral unbounded",
        "control/rftc.py",
        "cs[CS_IP + i] = min(lim, max(-lim, cs[CS_IP + i] - cp[C_KI_P] * k_p * vartheta * h))",
        "cs[CS_IP + i] = cs[CS_IP + i] - cp[C_KI_P] * k_p * vartheta * h",
        [f"{SAFE}::test_the_practical_laws_integrals_are_held_within_the_bounds_they_estimate"],
    ),
    (
        "attitude integral unbounded",
        "control/rftc.py",
        "cs[CS_IA + i] = min(rho_a, max(-rho_a, cs[CS_IA + i] - cp[C_KI_A] * k_a * vth_a[i] * h))",
        "cs[CS_IA + i] = cs[CS_IA + i] - cp[C_KI_A] * k_a * vth_a[i] * h",
        [f"{SAFE}::test_the_practical_laws_integrals_are_held_within_the_bounds_they_estimate"],
    ),
    (
        "yaw command filter's rate limit removed",
        "control/rftc.py",
        "        r = min(rate_max, max(-rate_max, r))",
        "        r = r",
        ["tests/test_practical.py::test_the_filtered_yaw_turns_no_faster_than_its_limit"],
    ),
    (
        "force command's tilt limit removed",
        "control/rftc.py",
        "        hmax = tan_tilt * u[2]\n        if hxy > hmax:",
        "        hmax = tan_tilt * u[2]\n        if False:",
        ["tests/test_practical.py::test_force_command_limits_by_hand"],
    ),
    (
        "allocator: yaw kept whole",
        "model/actuators.py",
        "    s_y = max(hi, 0.0)",
        "    s_y = 1.0",
        ["tests/test_actuators.py::test_yaw_is_given_up_before_roll_and_pitch"],
    ),
    (
        "allocator: roll and pitch never scaled",
        "model/actuators.py",
        "    if lo > hi:  # roll/pitch",
        "    if False:  # roll/pitch",
        ["tests/test_actuators.py::test_yaw_is_given_up_before_roll_and_pitch"],
    ),
    (
        "the loop's allocated hook not called",
        "sim/loop.py",
        "        allocated(cp, cs, cveh, h_ctrl, unalloc)  # the law's hook: actuator feedback of saturation",
        "        pass",
        ["tests/test_stepping.py::test_replaying_logged_states_gives_the_logged_rotor_commands[indi-start1]"],
    ),
    (
        "sensor delay ring bypassed",
        "sim/loop.py",
        "(n_ctrl - delay if n_ctrl >= delay else 0) % (delay + 1)",
        "n_ctrl % (delay + 1)",  # the slot it writes: no delay
        ["tests/test_sensors.py::test_a_delay_hands_the_law_the_state_of_d_periods_before"],
    ),
    (
        "noise seed ignored",
        "model/sensors.py",
        "    seed = sim[L.SIM_SEED]",
        "    seed = 0.0",
        [f"{SAFE}::test_the_noise_and_the_turbulence_follow_their_seeds"],
    ),
    (
        "turbulence seed ignored",
        "model/wind.py",
        "    seed = sim[L.SIM_TURB_SEED]",
        "    seed = 0.0",
        [f"{SAFE}::test_the_noise_and_the_turbulence_follow_their_seeds"],
    ),
    (
        "campaign runs seeded one off",
        "studies/campaign.py",
        "rng = np.random.default_rng([self.seed, i])",
        "rng = np.random.default_rng([self.seed, i + 1])",
        [f"{SAFE}::test_campaign_run_i_is_drawn_from_numpys_generator_seeded_with_seed_and_i"],
    ),
    (
        "resume keeps a chunk short of rows",
        "studies/campaign.py",
        'return None if n == rows else f"{n} rows, {rows} expected"',
        "return None",
        ["tests/test_campaign.py::test_a_chunk_short_of_rows_is_flown_again"],
    ),
    (
        "l1's actuator feedback to its predictor with the wrong sign",
        "control/l1.py",
        "cs[CS_L1_ZHAT + i] -= h * cs[CS_L1_B3 + i] * unallocated[0] / m",
        "cs[CS_L1_ZHAT + i] += h * cs[CS_L1_B3 + i] * unallocated[0] / m",
        ["tests/test_l1.py::test_the_allocated_hook_takes_the_cut_back_from_the_predictor[thrust]"],
    ),
    (
        "campaign report's CVaR95 as the single 95th-percentile value",
        "studies/campaign_report.py",
        "    return float(x[-k:].mean())",
        "    return float(x[-k])",
        ["tests/test_campaign.py::test_cvar95_is_the_mean_of_the_worst_five_percent_not_one_percentile"],
    ),
    (
        "resume keeps an unreadable chunk",
        "studies/campaign.py",
        '        return f"unreadable ({type(exc).__name__})"',
        "        return None",
        ["tests/test_campaign.py::test_a_corrupt_chunk_is_named_and_flown_again"],
    ),
]

# One process imports what every copy shares (NumPy, numba, SciPy, pytest: about 0.7 s of each copy's second),
# then forks a child for each copy, ``at_once`` at a time: the child imports the copy's vtolftc, runs its tests
# with their output in a file, and exits with pytest's status. Reads {"at_once": n, "jobs": [[name, src, cache,
# out_file, [tests]], ...]} from stdin; prints {name: exit status}.
SERVER = r"""
import json, os, sys, traceback
import numpy, numba, scipy.linalg, pytest
spec = json.loads(sys.stdin.read())
running, status = {}, {}
def reap():
    pid, st = os.wait()
    status[running.pop(pid)] = os.waitstatus_to_exitcode(st)
for name, src, cache, out_file, tests in spec["jobs"]:
    while len(running) >= spec["at_once"]:
        reap()
    pid = os.fork()
    if pid == 0:
        fd = os.open(out_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.environ.update(VTOLFTC_CACHE_DIR=cache, PYTHONPATH=src)  # a process the tests start imports the copy too
        sys.path.insert(0, src)
        code = 3
        try:
            import vtolftc
            assert vtolftc.__file__.startswith(src), vtolftc.__file__
            code = int(pytest.main(["-q", "-x", "-p", "no:cacheprovider", "-o", "addopts=", *tests]))
        except BaseException:
            traceback.print_exc()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    running[pid] = name
while running:
    reap()
print(json.dumps(status))
"""


AT_ONCE_MAX = 4  # copies at once when run alone: each is a pytest process of a few hundred MB


@dataclass(frozen=True)
class Outcome:
    returncode: int
    stdout: str  # its output and errors, in order


def _copy(folder: Path, mutation: tuple | None) -> Path:
    """A copy of the package under ``folder``/src (with ``mutation`` applied); returns that src."""
    src = folder / "src"
    shutil.copytree(ROOT / "src" / "vtolftc", src / "vtolftc", ignore=shutil.ignore_patterns("__pycache__"))
    if mutation is not None:
        rel, old, new = mutation
        path = src / "vtolftc" / rel
        text = path.read_text()
        assert text.count(old) == 1, f"the mutation's text is not in {rel} exactly once: {old!r}"
        path.write_text(text.replace(old, new))
    return src


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every copy (the unmutated one first), numba's JIT off: one at a time under pytest-xdist (its workers keep
    every core busy already: a second copy at once would slow the worker beside it, which on an empty cache is
    compiling the loop), else one per core, at most AT_ONCE_MAX."""
    jobs = {"unmutated": (None, sorted({t for m in MUTATIONS for t in m[4]}))}
    jobs.update({m[0]: ((m[1], m[2], m[3]), m[4]) for m in MUTATIONS})
    spec = []
    for name, (mutation, tests) in jobs.items():
        folder = tmp_path_factory.mktemp("mutant")
        spec.append([name, str(_copy(folder, mutation)), str(folder / "cache"), str(folder / "out.txt"), tests])
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    env.pop("PYTHONPATH", None)
    at_once = 1 if os.environ.get("PYTEST_XDIST_WORKER") else min(AT_ONCE_MAX, os.cpu_count() or 1)
    server = subprocess.run([sys.executable, "-c", SERVER], input=json.dumps({"at_once": at_once, "jobs": spec}),
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)  # fmt: skip
    assert server.returncode == 0, server.stderr[-3000:]
    status = json.loads(server.stdout.splitlines()[-1])
    return {name: Outcome(status[name], Path(out_file).read_text()) for name, _, _, out_file, _ in spec}


def test_the_unmutated_copy_passes_every_mutation_test(outcomes):
    out = outcomes["unmutated"]
    assert out.returncode == 0, out.stdout[-3000:]


FAILED_ON_ASSERT = re.compile(r"^E\s+(assert\b|AssertionError|Failed:)", re.M)


@pytest.mark.parametrize("name, rel, old, new, tests", MUTATIONS, ids=[m[0] for m in MUTATIONS])
def test_the_mutation_is_caught(outcomes, name, rel, old, new, tests):
    out = outcomes[name]
    assert out.returncode == 1, f"{name}: expected failing tests, got exit {out.returncode}\n{out.stdout[-3000:]}"
    assert FAILED_ON_ASSERT.search(out.stdout), f"{name}: the tests failed, but not on an assertion\n{out.stdout[-3000:]}"
