"""The API reference builds from the docstrings with no warning (Sphinx, the ``docs`` extra)."""

import subprocess
import sys
from pathlib import Path

import pytest

COMPILED_LOOP = False  # nothing here runs the compiled loop in this process (conftest._compiled_once)

ROOT = Path(__file__).resolve().parents[1]


def test_the_api_reference_builds_without_a_warning(tmp_path):
    pytest.importorskip("sphinx", reason="the docs extra (pip install -e '.[docs]') is not installed")
    p = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(ROOT / "docs" / "api"), str(tmp_path / "html")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    html = (tmp_path / "html" / "control.html").read_text()
    assert "Law" in html and "LAW_MODULES" in html  # the seam's own docstrings are in it
