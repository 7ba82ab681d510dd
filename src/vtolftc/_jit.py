"""The compile decorators of the package (``kernel``, ``leaf``, ``allocating``, ``allocating_leaf``,
``lanes``), and where their compiled code is kept.

``error_model="numpy"``: a division by zero gives inf or NaN (IEEE) instead of raising, so
a diverging run ends with a named exit status rather than an exception deep in a kernel.

Compiled code is kept on disk between processes, in a folder named after a hash of the
package's source (every ``.py`` file under ``vtolftc/`` but those of ``UNCOMPILED``). numba's own
cache checks only the file of the cached function, so after an edit of a callee in another file
it would load a stale loop; here any edit of a file compiled code can depend on gives a new
folder, and nothing stale is ever run. ``UNCOMPILED`` names the folders and modules that hold no
compiled code and that no compiled module imports (the studies, the files and figures, the
integrations, the command line: ``tests/test_house.py`` checks it from the imports), so an edit
there, which cannot change compiled code, keeps the compiled code on disk. The folder is the first writable one of: ``$VTOLFTC_CACHE_DIR``,
``$NUMBA_CACHE_DIR/vtolftc``, ``$XDG_CACHE_HOME/vtolftc`` (or ``~/.cache/vtolftc``), and
``<tempdir>/vtolftc-cache-<uid>``. Where none is writable, the package compiles in memory in
every process (the loop alone: about a minute) and says so once with a ``CacheWarning`` (``notice_if_uncached``).
Folders of other source hashes that were not used for a week are removed.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

from numba import njit
from numba.core import caching
from numba.core.compiler import Compiler

from .errors import CacheWarning

PACKAGE_DIR = Path(__file__).resolve().parent


# the parts of the package with no compiled code that no compiled module imports (paths under vtolftc/)
UNCOMPILED = ("studies", "io", "integrations", "flight", "cli.py", "_moved.py")


def hashed(rel: Path) -> bool:
    """Whether a file of the package (its path under ``vtolftc/``) is in ``source_hash``."""
    return rel.parts[0] not in UNCOMPILED


def source_hash() -> str:
    """SHA-256 of every ``.py`` file of the package compiled code can depend on (names and contents), hex."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        if not hashed(path.relative_to(PACKAGE_DIR)):
            continue
        h.update(str(path.relative_to(PACKAGE_DIR)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _candidates() -> list[Path]:
    out = []
    if os.environ.get("VTOLFTC_CACHE_DIR"):
        out.append(Path(os.environ["VTOLFTC_CACHE_DIR"]))
    if os.environ.get("NUMBA_CACHE_DIR"):
        out.append(Path(os.environ["NUMBA_CACHE_DIR"]) / "vtolftc")
    xdg = os.environ.get("XDG_CACHE_HOME")
    out.append(Path(xdg) / "vtolftc" if xdg else Path.home() / ".cache" / "vtolftc")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    out.append(Path(tempfile.gettempdir()) / f"vtolftc-cache-{uid}")
    return out


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except (OSError, RuntimeError):
        return False


STALE_DAYS = 7  # folders of other source hashes untouched this long are removed


def _prune(root: Path, keep: Path) -> None:
    """Remove the folders of other source hashes under ``root`` that nobody used for STALE_DAYS."""
    import shutil
    import time

    cutoff = time.time() - STALE_DAYS * 86400
    try:
        for d in root.iterdir():
            if d != keep and d.is_dir() and len(d.name) == 16 and d.stat().st_mtime < cutoff:
                shutil.rmtree(d, ignore_errors=True)
    except OSError:
        pass


def _cache_folder() -> tuple[Path | None, list[str]]:
    tried = []
    stamp = source_hash()[:16]
    for root in _candidates():
        folder = root / stamp
        if _writable(folder):
            _prune(root, folder)
            return folder, tried
        tried.append(str(root))
    return None, tried


CACHE_FOLDER, _TRIED = _cache_folder()
SOURCE_STAMP = CACHE_FOLDER.name if CACHE_FOLDER is not None else None
_noticed = False


def notice_if_uncached() -> None:
    """Warn once per process (CacheWarning) when compiled code cannot be kept on disk.

    Called by ``simulate`` and the command line rather than at import, so that the command line
    can print it as one line.
    """
    global _noticed
    if CACHE_FOLDER is None and not _noticed:
        _noticed = True
        warnings.warn(
            "no writable cache folder (tried " + ", ".join(_TRIED) + "): compiled code is not kept between "
            "processes and every process compiles the loop first (about a minute); set VTOLFTC_CACHE_DIR to a writable folder",
            CacheWarning,
            stacklevel=3,
        )


def is_compiled(function: str = "sim.loop._run_loop_impl") -> bool:
    """Whether the compiled code of one of the package's functions (its module's path under ``vtolftc``
    and its name: ``sim.loop._run_loop_impl``, the simulation loop) is on disk, so that a call loads it
    rather than compiling it first (the loop: about a minute on a fresh install). The function's own
    index file, not any of its module's: the module's small functions are on disk long before it is."""
    if CACHE_FOLDER is None:
        return False
    *module, name = function.split(".")
    try:
        return any((CACHE_FOLDER / "_".join(module)).glob(f"{module[-1]}.{name}-*.nbi"))
    except OSError:
        return False


class PackageCacheLocator(caching._CacheLocator):
    """numba cache locator for the package's own functions: one folder per source hash."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        rel = Path(py_file).resolve().relative_to(PACKAGE_DIR)
        self._path = CACHE_FOLDER / "_".join(rel.with_suffix("").parts)

    def get_cache_path(self):
        return str(self._path)

    def get_source_stamp(self):
        return SOURCE_STAMP  # the whole package's hash: any edit anywhere invalidates

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        if CACHE_FOLDER is None:
            return None
        try:
            Path(py_file).resolve().relative_to(PACKAGE_DIR)
        except ValueError:
            return None  # not one of ours: numba's own locators decide
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


_impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # renamed in numba 0.61
if PackageCacheLocator not in _impl._locator_classes:
    _impl._locator_classes.insert(0, PackageCacheLocator)

# The kernels allocate nothing and count no references (numba's ``_nrt=False``): every array
# they see is owned by a caller for the whole call, so the reference counts numba would otherwise
# keep at every call, view and tuple (about 100 atomic updates a step, 45 % of a step, and one
# counter shared by the threads of a batch) have nothing to protect. A function that allocates
# is ``allocating`` (numba's default); it may call kernels, not the other way round.
kernel = njit(cache=CACHE_FOLDER is not None, error_model="numpy", _nrt=False)
# small kernels called several times a step: inlined into their callers at numba's IR level
leaf = njit(cache=CACHE_FOLDER is not None, error_model="numpy", inline="always", _nrt=False)
allocating = njit(cache=CACHE_FOLDER is not None, error_model="numpy")
# the simulation loop: an allocating function that releases the GIL while it flies, so that runs in
# threads fly on separate cores (``vtolftc.studies.flights``); it touches no Python object
releasing = njit(cache=CACHE_FOLDER is not None, error_model="numpy", nogil=True)
# small functions that make an array over a caller's memory (numba.carray, ``sim.addresses``), inlined
allocating_leaf = njit(cache=CACHE_FOLDER is not None, error_model="numpy", inline="always")


class NoAliasCompiler(Compiler):
    """numba's compiler with every array argument declared not to alias another (LLVM ``noalias``)."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


# a loop over the lanes of a block (``vtolftc.sim.lane_kernels``): its arrays are declared not to alias,
# so that LLVM vectorises the loop without a run-time check per pair of arrays (it gives up past a few).
# The contract: no two array arguments of such a function reach the same memory (each is its own allocation,
# or a view of one that no other argument's view overlaps).
lanes = njit(cache=CACHE_FOLDER is not None, error_model="numpy", _nrt=False, nogil=True,
             pipeline_class=NoAliasCompiler)  # fmt: skip
# the loop in lane form (``vtolftc.sim.lane_loop``): calls the blocks, without the GIL (blocks fly in threads)
lane_driver = njit(cache=CACHE_FOLDER is not None, error_model="numpy", _nrt=False, nogil=True)
