"""Output folders that never hold a torn or stale file.

* Every file is written to a temporary name in its own folder and renamed into place
  (``atomic_path``): a reader sees the old file, the whole new one, or none, never a part.
* ``OutputFolder`` is checked and created before a run starts (a path that is a file, under
  a file, or not writable is refused at once), and holds an exclusive lock
  (``.vtolftc.lock``, ``fcntl.flock``) while it writes: a second process writing the same
  folder is refused with a clear message instead of tearing the first one's files.
* A folder is either new, empty, or one that vtolftc wrote (it lists what it wrote in
  ``.vtolftc-manifest.json``). The files of the previous manifest are removed before the new
  run writes, so nothing stale stands beside the new results; a folder holding files that
  vtolftc did not write is refused, naming one of them.

``metrics.json`` is written last by every writer of a run, so a ``metrics.json`` always
stands beside complete data.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import OutputError


def folder_name(name: str) -> str:
    """A name (a scenario's, a controller's, a Python controller's ``module:factory``) as one safe
    folder name: no separators, no '..', no control characters."""
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")
    return slug[:100] or "scenario"


LOCK_NAME = ".vtolftc.lock"
MANIFEST_NAME = ".vtolftc-manifest.json"
TMP_PREFIX = ".vtolftc-tmp-"


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path``; renamed onto ``path`` when the block ends without error.

    On an error (or an interrupt) the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def acquire_lock(folder: str | Path) -> int:
    """Take ``folder``'s exclusive lock (``LOCK_NAME``, ``fcntl.flock``) and return its descriptor;
    closing the descriptor releases it. OSError if the lock file cannot be opened there,
    BlockingIOError if another process holds the lock."""
    fd = os.open(Path(folder) / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        import fcntl

        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except ImportError:  # pragma: no cover - not POSIX: no lock, the rest still holds
        pass
    except OSError:
        os.close(fd)
        raise BlockingIOError(f"{folder}: another process holds {LOCK_NAME}") from None
    return fd


def _files(folder: Path) -> list[str]:
    """Every file below ``folder`` (relative, sorted), without the lock and the manifest."""
    out = []
    for p in folder.rglob("*"):
        if p.is_file() or p.is_symlink():
            rel = p.relative_to(folder).as_posix()
            if rel not in (LOCK_NAME, MANIFEST_NAME):
                out.append(rel)
    return sorted(out)


class OutputFolder:
    """A folder a command writes its results into; use as a context manager.

    ``OutputFolder(path, "--out")`` checks, creates and locks the folder and removes what a
    previous vtolftc command wrote there; leaving the block writes the manifest of what is
    there now and releases the lock. ``what`` names the option in error messages.
    """

    def __init__(self, path: str | Path, what: str = "--out", clean: bool = True):
        self.path = Path(path)
        self.what = what
        self.clean = clean  # False: add to what is there (``vtolftc report RUN_DIR``), remove nothing
        self._lock_fd: int | None = None
        self._foreign: set[str] = set()

    def __enter__(self) -> OutputFolder:
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def _error(self, allowed: str) -> OutputError:
        return OutputError(f"{self.what} = '{self.path}': {allowed}")

    def open(self) -> None:
        p = self.path
        if p.exists() and not p.is_dir():
            raise self._error("a folder (this path is a file)")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise self._error(f"a folder that can be created ({exc.strerror or exc})") from None
        try:
            fd = acquire_lock(p)
        except BlockingIOError:
            raise self._error("a folder no other vtolftc process is writing (another one holds its lock now)") from None
        except OSError as exc:
            raise self._error(f"a writable folder ({exc.strerror or exc})") from None
        self._lock_fd = fd
        try:
            if self.clean:
                self._clean()
            else:
                self._foreign = set(_files(p)) - self._owned()
        except BaseException:
            self._release()
            raise

    def _owned(self) -> set[str]:
        """What vtolftc wrote here: the files of this folder's manifest and of every manifest below it
        (a run folder inside a compare folder that ``vtolftc report`` added to), those manifests too."""
        owned = self._manifest_files(self.path / MANIFEST_NAME)
        for rel in _files(self.path):
            sub = Path(rel)
            if sub.name in (MANIFEST_NAME, LOCK_NAME) and len(sub.parts) > 1:
                owned.add(rel)
            if sub.name == MANIFEST_NAME and len(sub.parts) > 1:
                owned |= {(sub.parent / f).as_posix() for f in self._manifest_files(self.path / sub)}
        return owned

    def _manifest_files(self, manifest: Path) -> set[str]:
        if not manifest.is_file():
            return set()
        try:
            return set(json.loads(manifest.read_text(encoding="utf-8"))["files"])
        except (OSError, ValueError, KeyError, TypeError):
            raise self._error(f"a folder whose {manifest.relative_to(self.path)} is readable (it is corrupt; remove it)") from None

    def _clean(self) -> None:
        """Remove what the previous vtolftc command wrote; refuse files it did not write."""
        p = self.path
        owned = self._owned()
        manifest = p / MANIFEST_NAME
        present = _files(p)
        foreign = [f for f in present if f not in owned and not Path(f).name.startswith(TMP_PREFIX)]
        if foreign:
            raise self._error(
                f"an empty folder or one vtolftc wrote; it holds {len(foreign)} file(s) vtolftc did not write, "
                f"e.g. '{foreign[0]}' (choose another folder or empty this one)"
            )
        for rel in present:  # our previous files and any temporary file a killed writer left
            (p / rel).unlink(missing_ok=True)
        for d in sorted((q for q in p.rglob("*") if q.is_dir()), key=lambda q: len(q.parts), reverse=True):
            with contextlib.suppress(OSError):
                d.rmdir()  # only empty folders go
        manifest.unlink(missing_ok=True)

    def close(self) -> None:
        """Write the manifest of every file in the folder now, and release the lock."""
        if self._lock_fd is None:
            return
        try:
            files = [f for f in _files(self.path) if not Path(f).name.startswith(TMP_PREFIX) and f not in self._foreign]
            write_text(self.path / MANIFEST_NAME, json.dumps({"files": files}, indent=1) + "\n")
        finally:
            self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing releases the flock
            self._lock_fd = None
