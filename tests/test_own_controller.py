"""A controller written in Python, flown by the compiled simulator (vtolftc.sim.callback):
equal to the built-in law it re-implements, every mistake a named status, the command line, the docs."""

import json
import re
import textwrap
import warnings
import weakref
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vtolftc import Command, Controller, load_scenario, simulate
from vtolftc.cli import main
from vtolftc.errors import ScenarioWarning
from vtolftc.model import airframe
from vtolftc.sim.result import ExitStatus

COMPILED_BATCH = True  # flies the batch engine (conftest._compiled_once)

ROOT = Path(__file__).resolve().parents[1]
PLANT = ("p", "v", "q", "omega", "T_n", "tau_n", "T_bar", "tau_bar", "rotor_cmd", "rotor_thrust")


def _scn(name="quad-rotor-fault", *sets):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return load_scenario(name, ["sim.t_final=6", "faults.onset=2", "faults.rotor_onset=[2,2,2,2]", *sets])


class NumpySE3:
    """RotorPy's SE3Control as vtolftc's se3 states it (control/se3.py), written again in NumPy."""

    name = "numpy_se3"

    def __init__(self, scenario):
        c, v = scenario.controller, scenario.model_vehicle()
        self.kp, self.kd, self.kr, self.kw = np.array(c.se3_kp_pos), np.array(c.se3_kd_pos), c.se3_kp_att, c.se3_kd_att
        self.m, self.g, self.J = v.mass, v.gravity, np.array(v.J)
        self.resets = 0

    def reset(self):
        self.resets += 1

    def step(self, t, s, sp):
        p, vel, w = (np.asarray(a) for a in (s.position, s.velocity, s.omega))
        qw, qx, qy, qz = s.quaternion
        R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                      [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                      [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])  # fmt: skip
        f = self.m * (-self.kp * (p - sp.position) - self.kd * (vel - sp.velocity) + sp.acceleration + [0, 0, self.g])
        b3 = f / np.linalg.norm(f)
        b2 = np.cross(b3, [np.cos(sp.yaw), np.sin(sp.yaw), 0.0])
        b2 /= np.linalg.norm(b2)
        rd = np.column_stack([np.cross(b2, b3), b2, b3])
        s_ = 0.5 * (rd.T @ R - R.T @ rd)
        e_r = np.array([-s_[1, 2], s_[0, 2], -s_[0, 1]])
        e_w = w - [0.0, 0.0, sp.yaw_rate]
        return Command.wrench(f @ R[:, 2], self.J @ (-self.kr * e_r - self.kw * e_w) + np.cross(w, self.J @ w))


@pytest.mark.parametrize("preset", ["quad-rotor-fault", "quad-rotor-fault-noisy"], ids=["exact", "noisy_delayed"])
def test_a_numpy_se3_equals_the_built_in_se3(preset):
    scn = _scn(preset).with_controller("se3")
    theirs = simulate(scn, "se3")
    ctrl = NumpySE3(scn)
    mine = simulate(scn, ctrl)
    assert mine.status is theirs.status is ExitStatus.COMPLETED and mine.controller == "numpy_se3"
    assert mine.log.shape == theirs.log.shape and ctrl.resets == 1
    for name in PLANT:
        np.testing.assert_allclose(mine[name], theirs[name], rtol=0, atol=1e-12, err_msg=name)
    assert not np.any(mine["u_c"]) and np.any(theirs["u_c"])  # the law's internals: a built-in law's own
    m = mine.metrics()
    assert m["pos_err_rms_settled"] == pytest.approx(theirs.metrics()["pos_err_rms_settled"], abs=1e-12)


def test_a_command_of_any_form_flies_the_run_command_wrench_flies():
    """Command.wrench takes the bridge's fast path (its finiteness checked in compiled code); any
    other object with thrust and torque the general one: the same commands, the same run."""
    scn = _scn().with_controller("se3")

    class As:
        def __init__(self, form):
            self.inner, self.form = NumpySE3(scn), form

        def step(self, t, s, sp):
            return self.form(self.inner.step(t, s, sp))

    fast = simulate(scn, As(lambda c: c))
    for form in (lambda c: SimpleNamespace(thrust=c.thrust, torque=tuple(c.torque)),
                 lambda c: Command.wrench(float(c.thrust), c.torque.tolist())):  # fmt: skip
        other = simulate(scn, As(form))
        assert other.status is fast.status is ExitStatus.COMPLETED
        np.testing.assert_array_equal(other.log, fast.log)


def test_what_a_controller_keeps_is_never_overwritten_and_what_it_lets_go_is_reused():
    scn = _scn("quad-rotor-fault-noisy", "sim.t_final=0.3")

    class Watch(NumpySE3):
        def __init__(self, scenario, keep):
            super().__init__(scenario)
            self.keep, self.kept, self.seen, self.same, self.last = keep, [], [], [], None

        def step(self, t, s, sp):
            arrays = (s.position, s.velocity, s.quaternion, s.omega, sp.position, sp.velocity, sp.acceleration)
            self.seen.append([a.copy() for a in arrays] + [np.array([sp.yaw, sp.yaw_rate, t])])
            self.same.append(self.last is not None and self.last[0]() is s and self.last[1]() is sp)
            self.last = weakref.ref(s), weakref.ref(sp)  # holds neither
            if self.keep == "arrays":
                self.kept.append(arrays)
            elif self.keep == "views":
                self.kept.append((s.omega[1:], sp.velocity[:2]))
            elif self.keep == "objects":
                self.kept.append((s, sp))
            return super().step(t, s, sp)

    let_go = Watch(scn, None)
    ref = simulate(scn, let_go)
    assert all(let_go.same[1:])  # one State and one Setpoint for the whole run, written in place
    assert len(let_go.seen) == 301 and not np.array_equal(let_go.seen[0][0], let_go.seen[-1][0])
    for keep in ("arrays", "views", "objects"):
        ctrl = Watch(scn, keep)
        run = simulate(scn, ctrl)
        np.testing.assert_array_equal(run.log, ref.log)
        assert not any(ctrl.same)  # each step's objects are fresh while the last ones are held
        for held, seen in zip(ctrl.kept, ctrl.seen, strict=True):
            if keep == "views":
                np.testing.assert_array_equal(held[0], seen[3][1:])
                np.testing.assert_array_equal(held[1], seen[5][:2])
            else:
                arrays = held if keep == "arrays" else (held[0].position, held[0].velocity, held[0].quaternion,
                                                        held[0].omega, held[1].position, held[1].velocity,
                                                        held[1].acceleration)  # fmt: skip
                for a, b in zip(arrays, seen, strict=False):
                    np.testing.assert_array_equal(a, b)
                if keep == "objects":
                    np.testing.assert_array_equal([held[1].yaw, held[1].yaw_rate], seen[-1][:2])
        for a, b in zip(ctrl.seen, let_go.seen, strict=True):
            np.testing.assert_array_equal(np.concatenate(a), np.concatenate(b))


def test_the_bridge_takes_only_the_arrays_it_was_built_for():
    from vtolftc.sim.bridge import NDIM, START, address_table

    arrays = [np.zeros((2,) * d, dtype=np.int64 if i == START else np.float64) for i, d in enumerate(NDIM)]
    assert address_table(arrays[:15], arrays[15:]).size == 4 * len(NDIM)
    for i, bad in ((0, np.zeros(4)[::2]), (START, np.zeros(2)), (7, np.zeros(4))):
        wrong = list(arrays)
        wrong[i] = bad
        with pytest.raises(ValueError, match=f"array {i} is"):
            address_table(wrong[:15], wrong[15:])
    with pytest.raises(ValueError, match="35 arrays, the compiled side takes 36"):
        address_table(arrays[:15], arrays[15:-1])


def test_a_rotor_level_command_reproduces_the_wrench_level_run():
    scn = _scn().with_controller("se3")

    class Rotors:
        def __init__(self):
            self.inner = Controller(scn, "se3")  # the compiled law, stepped from Python: its rotor commands

        def step(self, t, s, sp):
            return Command.rotors(self.inner.step(t, s, sp).rotor_thrusts)

    theirs, mine = simulate(scn, "se3"), simulate(scn, Rotors())
    assert mine.controller == "Rotors" and mine.status is ExitStatus.COMPLETED
    for name in ("p", "q", "rotor_cmd"):
        np.testing.assert_allclose(mine[name], theirs[name], rtol=0, atol=1e-9, err_msg=name)


def test_a_python_controller_flies_a_hexacopter_through_its_lost_rotor_as_the_built_in_law():
    """At wrench level through the constrained allocator (rotor 2 out at 10 s), and at rotor level
    with six thrusts: each the built-in se3's run."""
    scn = load_scenario("hexa-fault", ["sim.t_final=13"]).with_controller("se3")
    theirs = simulate(scn, "se3")
    mine = simulate(scn, NumpySE3(scn))
    assert mine.status is theirs.status is ExitStatus.COMPLETED and mine.n_rotors == 6
    for name in (n for n in PLANT if not n.startswith("rotor_")):
        np.testing.assert_allclose(mine[name], theirs[name], rtol=0, atol=1e-9, err_msg=name)
    # six rotors for four wrench components: the wrench they make is the law's to 1e-9, their split along
    # B's null space is set by the allocator's small regularisation (eps = 1e-6) and amplifies rounding
    B = airframe.effectiveness(scn.vehicle)
    np.testing.assert_allclose(mine["rotor_cmd"] @ B.T, theirs["rotor_cmd"] @ B.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine["rotor_cmd"], theirs["rotor_cmd"], rtol=0, atol=1e-5)
    assert np.all(mine["rotor_cmd"][mine.time > 10.01, 1] == 0.0)

    class Rotors:
        def __init__(self):
            self.inner = Controller(scn, "se3")

        def step(self, t, s, sp):
            return Command.rotors(self.inner.step(t, s, sp).rotor_thrusts)

    # the same rounding, amplified along the null space while rotors saturate after the loss, flown on for
    # 3 s through the closed loop: the run agrees to 1e-6 (on a quad, with no null space, to 1e-9)
    six = simulate(scn, Rotors())
    for name in ("p", "q"):
        np.testing.assert_allclose(six[name], theirs[name], rtol=0, atol=1e-6, err_msg=name)
    before = six.time < 10.0
    made, want = six["rotor_cmd"] @ B.T, theirs["rotor_cmd"] @ B.T
    np.testing.assert_allclose(made[before], want[before], rtol=0, atol=1e-9)

    class Four:
        def step(self, t, s, sp):
            return Command.rotors([5.0, 5.0, 5.0, 5.0])

    bad = simulate(scn, Four())  # four thrusts for six rotors: the run ends, saying so
    assert bad.status is ExitStatus.CONTROLLER_ERROR and "6" in bad.controller_error


def test_rotorpys_se3control_flies_as_the_built_in_se3():
    pytest.importorskip("rotorpy")
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.hummingbird_params import quad_params

    from vtolftc.integrations.rotorpy import from_rotorpy

    scn = _scn("hummingbird-fault")
    theirs = simulate(scn, "se3")
    mine = simulate(scn, from_rotorpy(SE3Control(quad_params), quad_params))
    assert mine.controller == "SE3Control" and mine.status is ExitStatus.COMPLETED
    for name in PLANT:
        np.testing.assert_allclose(mine[name], theirs[name], rtol=0, atol=1e-12, err_msg=name)


class Faulty:
    def __init__(self, scenario, mistake):
        self.hover, self.mistake = scenario.vehicle.mass * scenario.vehicle.gravity, mistake

    def step(self, t, s, sp):
        if t < 1.0:
            return Command.wrench(self.hover, (0.0, 0.0, 0.0))
        return self.mistake(self)


@pytest.mark.parametrize(
    "mistake, words",
    [
        (lambda c: 1 / 0, "raised at t = 1 s: ZeroDivisionError: division by zero"),
        (lambda c: None, "step returned NoneType, not a vtolftc.Command"),
        (lambda c: Command.wrench(c.hover, (0.0, 0.0)), "its torque has 2 numbers, not 3"),
        (lambda c: Command.wrench(float("nan"), (0.0, 0.0, 0.0)), "its command is not finite"),
        (lambda c: Command.wrench(c.hover, (0.0, 0.0, float("inf"))), "torque [0.0, 0.0, inf]"),
        (lambda c: Command.rotors([1.0, 1.0, 1.0]), "its rotor_thrusts has 3 numbers, not 4"),
    ],
    ids=["raises", "none", "shape", "nan", "inf_torque", "rotors"],
)
def test_every_mistake_of_a_step_ends_the_run_with_controller_error_and_its_data(mistake, words, tmp_path):
    scn = _scn("airframe-fault")
    r = simulate(scn, Faulty(scn, mistake))
    assert r.status is ExitStatus.CONTROLLER_ERROR and str(r.status) == "controller_error"
    assert words in r.controller_error and r.controller_error.startswith("Faulty.step")
    assert r.t_end == pytest.approx(1.0) and r.time[-1] == pytest.approx(1.0)  # the data up to the mistake
    r.save(tmp_path)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["status"] == "controller_error" and words in m["controller_error"]
    assert (tmp_path / "controller_error.txt").exists() is (r.controller_traceback is not None)


MODULE = '''
from vtolftc import Command


class Hover:
    def __init__(self, scenario):
        self.f = scenario.vehicle.mass * scenario.vehicle.gravity

    def step(self, t, state, setpoint):
        if t >= {fail_at}:
            raise RuntimeError("my own bug")
        return Command.wrench(self.f, (0.0, 0.0, 0.0))


NOT_A_CONTROLLER = 3
'''


def test_the_command_line_flies_an_import_path_and_says_what_went_wrong(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mylaws.py").write_text(MODULE.format(fail_at=1e9))
    (tmp_path / "badlaws.py").write_text(MODULE.format(fail_at=0.5))
    sets = ["--set", "sim.t_final=2", "--set", "sim.max_pos_err=1e6", "--set", "faults.onset=1"]
    assert main(["run", "airframe-fault", "--controller", "mylaws:Hover", "--out", "ok", "--no-plots", *sets]) == 0
    assert json.loads((tmp_path / "ok" / "metrics.json").read_text())["controller"] == "Hover"
    capsys.readouterr()
    assert main(["run", "airframe-fault", "--controller", "badlaws:Hover", "--out", "bad", "--no-plots", *sets]) == 3
    err = capsys.readouterr().err
    line = next(ln for ln in err.splitlines() if "controller badlaws:Hover" in ln)
    assert "RuntimeError: my own bug" in line and "Traceback" not in err
    assert "my own bug" in (tmp_path / "bad" / "controller_error.txt").read_text()
    assert main(["run", "airframe-fault", "--controller", "badlaws:Hover", "--out", "dbg", "--no-plots", "--debug", *sets]) == 3
    assert "Traceback" in capsys.readouterr().err
    for path, words in (("nolaws:Hover", "importing 'nolaws' raised ModuleNotFoundError"),
                        ("mylaws:Missing", "'Missing' is not there"),
                        ("mylaws:NOT_A_CONTROLLER", "a class or factory")):  # fmt: skip
        assert main(["run", "airframe-fault", "--controller", path, "--no-plots", *sets]) == 2
        err = capsys.readouterr().err
        errors = [ln for ln in err.splitlines() if not ln.startswith("vtolftc: warning:")]
        assert len(errors) == 1 and words in errors[0] and "Traceback" not in err
    args = ["compare", "airframe-fault", "--controllers", "se3,mylaws:Hover", "--out", "cmp", *sets]
    assert main(args) == 0
    assert (tmp_path / "cmp" / "mylaws_Hover" / "metrics.json").exists()
    assert "| status | - | - | completed | completed |" in (tmp_path / "cmp" / "COMPARE.md").read_text()


def test_the_docs_example_runs_as_written(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "own-controller.md").read_text()
    code = re.search(r"## A PD-plus-gravity law.*?```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 40
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(textwrap.dedent(code), "own-controller.md", "exec"), {"__name__": "example"})  # noqa: S102
    out = capsys.readouterr().out
    assert out.startswith("position_error_limit")  # the PD law is lost after the fault ...
    assert "| recovered | - | [20 s, end] | yes | no |" in out  # ... the paper's law recovers
    assert (tmp_path / "runs" / "compare_pd_gravity" / "COMPARE.md").exists()


CAMPAIGN = """
base = "quad-rotor-fault"
[campaign]
name = "own"
runs = 4
seed = 3
controllers = ["se3", "ownlaws:NumpySE3"]
set = ["sim.t_final=6", "faults.onset=2", "faults.rotor_onset=[2,2,2,2]", "sim.log_dt=0.1", "metrics.settle_time=2"]
[campaign.vary]
"faults.rotor_eps[0]" = { uniform = [0.0, 0.4] }
"""


def test_a_campaign_flies_a_python_controller_in_processes_as_the_law_it_re_implements(tmp_path, monkeypatch):
    import inspect

    from vtolftc.studies.campaign import load_spec, read_rows, run_campaign
    from vtolftc.studies.campaign_report import report

    monkeypatch.chdir(tmp_path)
    source = "import numpy as np\n\nfrom vtolftc import Command\n\n\n" + inspect.getsource(NumpySE3)
    (tmp_path / "ownlaws.py").write_text(source)
    (tmp_path / "own.toml").write_text(CAMPAIGN)
    spec = load_spec(tmp_path / "own.toml")
    assert spec.python_controllers == ("ownlaws:NumpySE3",)
    out = run_campaign(spec, tmp_path / "c", threads=2)  # two worker processes
    assert out.flown_chunks == 1 and not out.interrupted
    rows = read_rows(tmp_path / "c").to_pylist()
    by = {(r["run"], r["controller"]): r for r in rows}
    assert len(rows) == 8
    for i in range(4):
        mine, theirs = by[(i, "ownlaws:NumpySE3")], by[(i, "se3")]
        assert mine["status"] == theirs["status"] == "completed"
        assert mine["pos_err_rms_settled"] == pytest.approx(theirs["pos_err_rms_settled"], rel=0, abs=1e-12)
    text = report(tmp_path / "c").read_text()
    assert "ownlaws:NumpySE3 " in text and "| ownlaws:NumpySE3 | 4 | 4 |" in text
    bad = CAMPAIGN.replace("ownlaws:NumpySE3", "nolaws:X")
    (tmp_path / "bad.toml").write_text(bad)
    from vtolftc import ConfigError

    with pytest.raises(ConfigError, match="importing 'nolaws' raised ModuleNotFoundError"):
        load_spec(tmp_path / "bad.toml")


def test_the_docs_rotorpy_example_runs_as_written(tmp_path, monkeypatch):
    pytest.importorskip("rotorpy")
    text = (ROOT / "docs" / "own-controller.md").read_text()
    code = re.search(r"## Any RotorPy controller\n\n```python\n(.*?)```", text, re.S).group(1)
    scope = {"__name__": "example"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(compile(code, "own-controller.md", "exec"), scope)  # noqa: S102
    assert scope["result"].status is ExitStatus.COMPLETED and scope["result"].controller == "SE3Control"
