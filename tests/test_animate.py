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
