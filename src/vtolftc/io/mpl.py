"""Matplotlib, imported only where a figure is drawn.

``pyplot()`` imports ``matplotlib.pyplot`` with the Agg backend on first use. Where Matplotlib's
configuration and cache folder cannot be written (an unwritable home, say), it would print
warnings of its own on import and build its font cache in a temporary folder anyway: here a
temporary folder is given to it at once, and that is said in one line (a VtolftcWarning).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import warnings
from pathlib import Path

from ..errors import VtolftcWarning

_pyplot = None


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def _config_folder() -> Path:
    """The folder Matplotlib would use for its configuration and font cache (MPLCONFIGDIR, else
    $XDG_CONFIG_HOME/matplotlib or ~/.config/matplotlib, as Matplotlib chooses on Linux)."""
    if os.environ.get("MPLCONFIGDIR"):
        return Path(os.environ["MPLCONFIGDIR"])
    xdg = os.environ.get("XDG_CONFIG_HOME")
    return Path(xdg) / "matplotlib" if xdg else Path.home() / ".config" / "matplotlib"


def pyplot():
    """``matplotlib.pyplot`` (Agg backend), imported on first call."""
    global _pyplot
    if _pyplot is None:
        folder = _config_folder()
        if not _writable(folder):
            temporary = tempfile.mkdtemp(prefix="vtolftc-matplotlib-")
            atexit.register(shutil.rmtree, temporary, True)
            os.environ["MPLCONFIGDIR"] = temporary
            warnings.warn(
                f"Matplotlib's folder {folder} is not writable: it uses a temporary one in this process "
                "(its font cache is built again each time; set MPLCONFIGDIR to a writable folder to keep it)",
                VtolftcWarning,
                stacklevel=2,
            )
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        _pyplot = plt
    return _pyplot


class LazyPyplot:
    """Stands for ``matplotlib.pyplot`` in a module's namespace; imports it at its first use."""

    def __getattr__(self, name):
        return getattr(pyplot(), name)
