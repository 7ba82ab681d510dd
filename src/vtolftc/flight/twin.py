"""``CController``: an exported C folder stepped from Python, as ``vtolftc.Controller`` is.

It builds the folder's sources as a shared library with the system C compiler (``$CC``, else ``cc``),
the strict flags of the folder's Makefile and ``-fPIC`` (``build``; nothing is written into the folder),
and loads it with ctypes. ``step(t, state, setpoint)`` returns the same ``Command`` as ``Controller.step``:
the twin test of a port is one loop over states calling both (docs/flight.md). Nothing is compiled
when vtolftc is installed: only here, when asked.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..base import records as L
from ..errors import ConfigError, VtolftcError
from ..sim.stepping import Command, Setpoint, State


class BuildError(VtolftcError):
    """The C compiler is missing or refused the folder's sources."""


def compiler() -> str | None:
    """The C compiler the twin builds with (``$CC`` or ``cc``), or None when there is none."""
    cc = os.environ.get("CC", "cc")
    return shutil.which(cc.split()[0]) and cc


def _structs(real):
    class State_(ctypes.Structure):
        _fields_ = [("position", real * 3), ("velocity", real * 3), ("quaternion", real * 4), ("omega", real * 3)]

    class Setpoint_(ctypes.Structure):
        _fields_ = [
            ("position", real * 3), ("velocity", real * 3), ("acceleration", real * 3), ("jerk", real * 3),
            ("snap", real * 3), ("yaw", real), ("yaw_rate", real), ("yaw_acceleration", real),
        ]  # fmt: skip

    class Output_(ctypes.Structure):
        _fields_ = [
            ("thrust", real), ("torque", real * 3), ("rotor_thrusts", real * L.MAX_ROTORS), ("unallocated", real * 4),
            ("n_rotors", ctypes.c_int), ("u_cz_nonpositive", ctypes.c_bool), ("barrier_left", ctypes.c_bool),
            ("force_limited", ctypes.c_bool), ("allocation_cut", ctypes.c_bool), ("rotors_detected", ctypes.c_int),
            ("diagnostics", real * L.N_COUT),
        ]  # fmt: skip

    return State_, Setpoint_, Output_


def _cache() -> Path:
    place = Path(os.environ.get("VTOLFTC_TWIN_DIR") or Path(tempfile.gettempdir()) / f"vtolftc-twin-{os.getuid()}")
    place.mkdir(parents=True, exist_ok=True)
    return place


def _compile(cmd: list[str], target: Path, what: str) -> None:
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    done = subprocess.run([*cmd, "-o", str(tmp)], capture_output=True, text=True)
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or ["(no message)"])[0]
        raise BuildError(f"{cmd[0]} could not build {what}: {first}")
    os.replace(tmp, target)


def build(folder: Path, precision: str | None = None, cc: str | None = None) -> Path:
    """The folder's shared library, built with the strict flags of its Makefile (``-std=c99 -Wall -Wextra
    -Werror -pedantic -O2``) and ``-fPIC``. Each object is kept by the hash of its source, the folder's
    headers, the flags and the compiler (in ``$VTOLFTC_TWIN_DIR``, else a folder of the temporary
    directory), so that folders exported from other scenarios build only their own parameters."""
    folder = Path(folder)
    manifest = json.loads((folder / "export.json").read_text())
    precision = precision or manifest["precision"]
    cc = cc or compiler()
    if not cc:
        raise BuildError("no C compiler: set CC or install one (cc)")
    flags = [*cc.split(), "-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    flags += ["-DVT_FLOAT"] if precision == "float" else []
    head = hashlib.sha256(" ".join(flags).encode())  # the folder's own path is not part of an object's key
    flags += ["-I", str(folder)]
    for f in sorted(folder.glob("*.h")):
        head.update(f.name.encode() + f.read_bytes())
    place = _cache()
    objs = []
    for src in manifest["sources"]:
        h = head.copy()
        h.update((folder / src).read_bytes())
        obj = place / f"{Path(src).stem}-{h.hexdigest()[:16]}.o"
        if not obj.exists():
            _compile([*flags, "-c", str(folder / src)], obj, f"{folder / src}")
        objs.append(obj)
    lib = place / ("libvtolftc-" + hashlib.sha256("".join(o.name for o in objs).encode()).hexdigest()[:16] + ".so")
    if not lib.exists():
        _compile([*cc.split(), "-shared", *map(str, objs), "-lm"], lib, f"{folder}")
    return lib


class CController:
    """The law of an exported folder (``vtolftc export-c``), built and stepped through ctypes.

    Args:
        folder: the exported folder.
        precision: "float" or "double"; default the precision it was exported with.
        cc: the C compiler (default ``$CC`` or ``cc``).
    """

    def __init__(self, folder, precision: str | None = None, cc: str | None = None):
        self.folder = Path(folder)
        if not (self.folder / "export.json").is_file():
            raise ConfigError("folder", str(folder), "a folder written by vtolftc export-c (it has export.json)")
        self.manifest = json.loads((self.folder / "export.json").read_text())
        self.precision = precision or self.manifest["precision"]
        if self.precision not in ("float", "double"):
            raise ConfigError("precision", precision, "one of 'float', 'double'")
        self.name = f"{self.manifest['controller']} (C, {self.precision})"
        self.n_rotors = int(self.manifest["n_rotors"])
        self._rotors = bool(self.manifest["rotors"])
        self._lib = ctypes.CDLL(str(build(self.folder, self.precision, cc)))
        self._real = ctypes.c_float if self.precision == "float" else ctypes.c_double
        self._S, self._P, self._O = _structs(self._real)
        self._ctx = ctypes.create_string_buffer(self._lib.vt_ctx_size())
        self._params = ctypes.c_char.in_dll(self._lib, "VT_PARAMS")
        self._state, self._setpoint, self._out = self._S(), self._P(), self._O()
        self._lib.vt_step.argtypes = [ctypes.c_void_p, self._real, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._lib.vt_init(self._ctx, ctypes.byref(self._params))
        self._dtype = np.float32 if self.precision == "float" else np.float64
        self._size = ctypes.sizeof(self._real)
        self._outp = ctypes.addressof(self._out)
        self._state_at = ctypes.addressof(self._state)
        self._setpoint_at = ctypes.addressof(self._setpoint)
        assert ctypes.sizeof(self._S) == L.N_X * self._size and ctypes.sizeof(self._P) == L.N_REFOUT * self._size
        buf = (ctypes.c_char * ctypes.sizeof(self._out)).from_buffer(self._out)
        self._head = np.frombuffer(buf, dtype=self._dtype, count=8 + L.MAX_ROTORS)  # views of the output struct
        self._diag = np.frombuffer(buf, dtype=self._dtype, count=L.N_COUT, offset=self._O.diagnostics.offset)
        self._reference = None

    def reset(self) -> None:
        """Forget the law's memory: the next step is a first step."""
        self._lib.vt_reset(self._ctx)

    def setpoint_at(self, t: float) -> Setpoint:
        """The exported scenario's own reference at ``t``."""
        if self._reference is None:
            from ..scenario.config import load_scenario
            from ..sim.stepping import Controller

            self._reference = Controller(load_scenario(self.folder / "scenario.toml"), self.manifest["controller"])
        return self._reference.setpoint_at(t)

    def step(self, t: float, state, setpoint: Setpoint | None = None, quat_order: str = "wxyz") -> Command:
        """One control step, as ``vtolftc.Controller.step``."""
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise ConfigError("t", t, "a finite time in seconds")
        if isinstance(state, State):
            x = state.as_array(quat_order)
        else:
            a = np.asarray(state, dtype=np.float64).reshape(-1)
            if a.size != L.N_X:
                raise ConfigError("state", state, f"a State or {L.N_X} numbers [p, v, q, omega]")
            x = State(a[0:3], a[3:6], a[6:10], a[10:13]).as_array(quat_order)
        sp = self.setpoint_at(t) if setpoint is None else setpoint
        if not isinstance(sp, Setpoint):
            raise ConfigError("setpoint", setpoint, "a vtolftc.Setpoint or None")
        # vt_state is x's own layout [p, v, q, omega] and vt_setpoint the reference record's (RO_*)
        xs = x.astype(self._dtype, copy=False)
        rs = sp.as_array().astype(self._dtype, copy=False)
        ctypes.memmove(self._state_at, xs.ctypes.data, L.N_X * self._size)
        ctypes.memmove(self._setpoint_at, rs.ctypes.data, L.N_REFOUT * self._size)
        self._lib.vt_step(self._ctx, float(t), self._state_at, self._setpoint_at, self._outp)
        o = self._out
        head = self._head.astype(np.float64)  # thrust, torque (3), rotor thrusts (MAX_ROTORS), unallocated (4)
        n = self.n_rotors
        return Command(
            thrust=float(head[0]),
            torque=head[1:4],
            rotor_thrusts=head[4 : 4 + n].copy() if self._rotors else None,
            unallocated=head[4 + L.MAX_ROTORS : 8 + L.MAX_ROTORS].copy() if self._rotors else None,
            u_cz_nonpositive=bool(o.u_cz_nonpositive),
            barrier_left=bool(o.barrier_left),
            force_limited=bool(o.force_limited),
            diagnostics=self._diag.astype(np.float64),
        )

    @property
    def detected_mask(self) -> int:
        """The rotors the C detector has found lost (bit j: rotor j, 0-based) after the last step."""
        return int(self._out.rotors_detected)
