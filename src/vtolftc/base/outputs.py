"""Output folders that never hold a torn or stale file.

* Every file is written to a temporary name in its own folder and renamed into place
  (``atomic_path``): a reader sees the old file, the whole new one, or none, never a part.
* ``OutputFolder`` is checked and created before a run starts (a path that is a file, under
  a file, or not writable is refused at once), and holds an exclusive lock
  (``.vtolftc.lock``, ``fcntl.flock``) while it writes: a second process writing the same
  folder is refused with a clear message instead of tearing the first one's files.
* A folder is either new, empty, or one that vtolftc wrote (it lists what it wrote in
  ``.vtolftc-manifest.json``, with the command that wrote it: its ``writer``). A rerun of the same
  command (the same command, scenario and controllers) removes the files of the previous manifest
  before it writes, so nothing stale stands beside the new results. Another command's outputs (a
  compare, a reproduce, a run of another scenario or controller, a campaign, run folders of other
  commands below it) are never removed unless the user says so (``overwrite``, the command line's
  ``--overwrite``): the folder is refused with one line naming what it holds. A folder holding
  files that vtolftc did not write is refused in every case, naming one of them.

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


def writer(command: str, scenario: str | None = None, controllers=()) -> dict:
    """The identity of a command's outputs, as a folder's manifest records it: a rerun with the same
    identity replaces them, any other command is refused (``OutputFolder``)."""
    return {"command": command, "scenario": scenario, "controllers": sorted(map(str, controllers))}


def describe_writer(w: dict | None) -> str:
    """A writer (``writer``) as the command line that wrote it, for messages."""
    if not isinstance(w, dict) or "command" not in w:
        return "an older vtolftc version's outputs (a manifest without its command)"
    text = f"vtolftc {w['command']}"
    if w.get("scenario"):
        text += f" {w['scenario']}"
    ctrls = w.get("controllers") or []
    if w["command"] == "run" and ctrls:
        text += f" --controller {ctrls[0]}"
    elif ctrls:
        text += f" --controllers {','.join(ctrls)}"
    return f"the outputs of `{text}`"


def _held(files: list[str]) -> str:
    """What a list of files is, in a few words: its top-level files and its folders."""
    top = sorted(f for f in files if "/" not in f)
    folders = sorted({f.split("/", 1)[0] for f in files if "/" in f})
    parts = []
    if top:
        parts.append(", ".join(top[:3]) + (f" and {len(top) - 3} more files" if len(top) > 3 else ""))
    if folders:
        parts.append(f"{len(folders)} folder{'s' if len(folders) != 1 else ''}")
    return " and ".join(parts) or "no files"


def _read_manifest(manifest: Path) -> dict:
    doc = json.loads(manifest.read_text(encoding="utf-8"))
    if not isinstance(doc, dict) or not isinstance(doc.get("files"), list):
        raise ValueError("not a manifest")
    return doc


def held_outputs(folder: str | Path) -> str | None:
    """What another vtolftc command left in ``folder`` (one phrase), or None where it holds none:
    a campaign (``campaign.json``), a manifest's outputs, or run folders with manifests of their own."""
    p = Path(folder)
    if not p.is_dir():
        return None
    if (p / "campaign.json").is_file():
        try:
            name = json.loads((p / "campaign.json").read_text(encoding="utf-8")).get("name")
        except (OSError, ValueError, AttributeError):
            name = None
        return f"campaign '{name}' (campaign.json, its chunks and report)" if name else "a campaign (campaign.json)"
    if (p / MANIFEST_NAME).is_file():
        try:
            doc = _read_manifest(p / MANIFEST_NAME)
        except (OSError, ValueError):
            return f"a vtolftc folder whose {MANIFEST_NAME} is corrupt"
        return f"{describe_writer(doc.get('writer'))} ({_held(doc['files'])})"
    nested = sorted(q.parent.relative_to(p).as_posix() for q in p.rglob(MANIFEST_NAME))
    if nested:
        more = f" and {len(nested) - 1} more" if len(nested) > 1 else ""
        return f"the outputs of {len(nested)} other vtolftc command{'s' if len(nested) > 1 else ''} (in '{nested[0]}'{more})"
    return None


class OutputFolder:
    """A folder a command writes its results into; use as a context manager.

    ``OutputFolder(path, "--out", identity=writer("run", scenario, [controller]))`` checks, creates
    and locks the folder and removes what the same command wrote there before; another command's
    outputs are refused unless ``overwrite``; leaving the block writes the manifest of what is
    there now, with ``identity``, and releases the lock. ``what`` names the option in error messages.
    """

    def __init__(
        self,
        path: str | Path,
        what: str = "--out",
        clean: bool = True,
        identity: dict | None = None,
        overwrite: bool = False,
    ):
        self.path = Path(path)
        self.what = what
        self.clean = clean  # False: add to what is there (``vtolftc report RUN_DIR``), remove nothing
        self.identity = identity  # None: an anonymous writer (the API's own folders), as before
        self.overwrite = overwrite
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
            else:  # adding to another command's folder: it keeps that command's identity
                self._foreign = set(_files(p)) - self._owned()
                if (p / MANIFEST_NAME).is_file():
                    self.identity = self._manifest(p / MANIFEST_NAME).get("writer")
        except BaseException:
            self._release()
            raise

    def _nested(self) -> tuple[set[str], list[str]]:
        """The manifests below this folder's own: (what those that belong to its outputs list, the
        folders of those that do not). A nested manifest belongs when this folder's manifest lists
        files in its folder (a run folder of a compare that ``vtolftc report`` added to), or when
        this writer is anonymous or told to overwrite; any other is another command's outputs."""
        top = self._manifest_files(self.path / MANIFEST_NAME)
        owned: set[str] = set()
        others: list[str] = []
        for rel in _files(self.path):
            sub = Path(rel)
            if len(sub.parts) < 2 or sub.name not in (MANIFEST_NAME, LOCK_NAME):
                continue
            folder = sub.parent.as_posix()
            mine = self.identity is None or self.overwrite or any(f.startswith(folder + "/") for f in top)
            if not mine:
                if sub.name == MANIFEST_NAME:
                    others.append(folder)
                continue
            owned.add(rel)
            if sub.name == MANIFEST_NAME:
                owned |= {(sub.parent / f).as_posix() for f in self._manifest_files(self.path / sub)}
        return owned, sorted(others)

    def _owned(self) -> set[str]:
        """What vtolftc wrote here: the files of this folder's manifest and of every manifest below it
        that belongs to the same outputs (``_nested``), those manifests too."""
        return self._manifest_files(self.path / MANIFEST_NAME) | self._nested()[0]

    def _manifest(self, manifest: Path) -> dict:
        try:
            return _read_manifest(manifest)
        except (OSError, ValueError, TypeError):
            raise self._error(f"a folder whose {manifest.relative_to(self.path)} is readable (it is corrupt; remove it)") from None

    def _manifest_files(self, manifest: Path) -> set[str]:
        if not manifest.is_file():
            return set()
        return set(map(str, self._manifest(manifest)["files"]))

    def _refuse_other_outputs(self) -> None:
        """Refuse a folder that holds another command's outputs, unless ``overwrite``: a manifest of
        another writer, or manifests below it that are not its own outputs' (``_nested``)."""
        p = self.path
        if self.overwrite:
            return
        manifest = p / MANIFEST_NAME
        if manifest.is_file() and self._manifest(manifest).get("writer") != self.identity:
            held = held_outputs(p)
        else:
            others = self._nested()[1]
            if not others:
                return  # new, empty, our own outputs again, or files vtolftc did not write (refused by name)
            held = held_outputs(p / others[0]) or "another command's outputs"
            held = f"{held} in '{others[0]}'" + (f" and {len(others) - 1} more folders" if len(others) > 1 else "")
        raise self._error(
            f"a new folder or one this same command wrote; it holds {held}: choose another {self.what}, "
            "or add --overwrite to replace them"
        )

    def _clean(self) -> None:
        """Remove what the previous vtolftc command wrote; refuse files it did not write."""
        p = self.path
        if (p / "campaign.json").is_file() and not (p / MANIFEST_NAME).is_file():
            raise self._error(f"a new folder or one this same command wrote; it holds {held_outputs(p)}: choose another {self.what}")
        self._refuse_other_outputs()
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
            doc = {"files": files} if self.identity is None else {"writer": self.identity, "files": files}
            write_text(self.path / MANIFEST_NAME, json.dumps(doc, indent=1) + "\n")
        finally:
            self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing releases the flock
            self._lock_fd = None
