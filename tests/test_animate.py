"""`vtolftc animate RUN_DIR`: a GIF of the saved run, the faulted rotor red from its onset."""

import numpy as np
import pytest
from PIL import Image

from vtolftc.cli import main
from vtolftc.io.animate import animate


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("anim") / "r"
    sets = ["--set", "sim.t_final=4", "--set", "faults.onset=2", "--set", "faults.rotor_onset=[2,2,2,2]",
            "--set", "sim.log_dt=0.1"]  # fmt: skip
    assert main(["run", "crazyflie-fault", "--out", str(out), "--no-plots", *sets]) == 0
    return out


def _red(frame) -> int:
    a = np.asarray(frame.convert("RGB")).astype(int)
    return int(((a[..., 0] > 200) & (a[..., 1] < 60) & (a[..., 2] < 60)).sum())


def test_the_gif_has_a_frame_per_log_step_and_the_faulted_rotor_turns_red(run_dir):
    seen = []
    animate(run_dir, progress=lambda i, n: seen.append((i, n)))  # what `vtolftc animate` shows on a terminal
    gif = Image.open(run_dir / "animation.gif")
    assert gif.n_frames == 41  # 41 log rows, a frame each (at most 200 frames)
    assert seen == [(i, gif.n_frames) for i in range(gif.n_frames)]
    gif.seek(3)  # t = 0.3 s: before the fault
    before = _red(gif)
    gif.seek(36)  # t = 3.6 s: after it
    after = _red(gif)
    gif.seek(0)
    legend = _red(gif)  # the legend's red key, in every frame
    assert before == legend and after > legend + 20
    assert main(["run", "crazyflie-fault", "--out", str(run_dir), "--no-plots", "--set", "sim.t_final=1"]) == 0
    assert not (run_dir / "animation.gif").exists()  # it was vtolftc's, and the new run replaced it


def test_bad_animation_requests_are_one_line(run_dir, tmp_path, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.avi")]) == 2
    assert "ending in .gif or .mp4" in capsys.readouterr().err
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "missing" / "a.gif")]) == 2


def test_every_rotor_has_its_arm_from_the_centre_and_its_arrow_along_its_own_axis():
    # the frame was drawn as a quadrotor's two crossing lines (rotors 1-3 and 2-4) for any rotor count, and the
    # arrows along body z whatever a rotor's tilt
    import math

    from vtolftc import load_scenario
    from vtolftc.io.animate import frame
    from vtolftc.model import airframe

    tilt = [[0.0, 0.0, 1.0]] * 5 + [[0.6, 0.0, 0.8]]
    scn = load_scenario("hexa-fault", [f"vehicle.rotor_axes={tilt}"])
    body, axes = airframe.positions(scn.vehicle), airframe.axes(scn.vehicle)
    p = np.array([1.0, 2.0, 3.0])
    yaw = math.pi / 2  # body x to earth y
    q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    thrust = np.array([1.0, 2.0, 0.0, 4.0, np.nan, 3.0])
    arms, arrows = frame(p, q, body, axes, thrust, 4.0, 0.5)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert arms.shape == arrows.shape == (6, 2, 3)
    np.testing.assert_allclose(arms[:, 0], np.tile(p, (6, 1)))  # every arm from the centre ...
    np.testing.assert_allclose(arms[:, 1], p + body @ turn.T, atol=1e-15)  # ... to its own rotor, turned
    np.testing.assert_allclose(arrows[:, 0], arms[:, 1])
    np.testing.assert_allclose(arrows[5, 1] - arrows[5, 0], turn @ [0.6, 0.0, 0.8] * 3.0 / 4.0 * 0.5, atol=1e-15)
    np.testing.assert_allclose(arrows[3, 1] - arrows[3, 0], [0.0, 0.0, 0.5], atol=1e-15)  # upright, at full thrust
    assert np.isnan(arrows[4, 1]).all()  # no thrust logged: no arrow
