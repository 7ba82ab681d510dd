"""Arrays handed to compiled code once, as a table of their addresses and shapes.

numba's dispatcher types and unboxes every argument of every call: about 0.1 us an array, and a
tuple of arrays is typed in Python (about 3 us for 20). A function called from Python once per
control step with many arrays that live as long as its caller (a run's loop state, a controller's
parameters and memory) takes instead one int64 array, ``table(arrays)``, and rebuilds each array in
compiled code (``vector(tab, i)``, ``matrix``, ``block``, ``int_vector``: ``numba.carray`` over the
address): no copy, no allocation, the caller's memory. ``sim.bridge`` (a Python controller's run) and ``sim.stepping.Controller`` use it.

The arrays must be C-contiguous and outlive every call that reads the table; their dtypes and
dimensions are the compiled function's to know (``table`` checks what it is told).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np
from numba import carray, config, types
from numba.extending import intrinsic

from .._jit import allocating_leaf

WIDTH = 4  # a table row: address, then up to three extents


def table(arrays, ndims, int64_at=()) -> np.ndarray:
    """The table (int64, WIDTH per array) of ``arrays``, each C-contiguous, of the number of
    dimensions ``ndims`` gives and float64 (int64 at the indices ``int64_at``); ValueError naming
    the first that is not."""
    arrays = tuple(arrays)
    if len(arrays) != len(ndims):
        raise ValueError(f"address table: {len(arrays)} arrays, the compiled side takes {len(ndims)}")
    tab = np.zeros((len(arrays), WIDTH), dtype=np.int64)
    for i, a in enumerate(arrays):
        dtype = np.dtype(np.int64 if i in int64_at else np.float64)
        if not isinstance(a, np.ndarray) or a.dtype != dtype or a.ndim != ndims[i] or not a.flags.c_contiguous:
            what = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise ValueError(f"address table: array {i} is {what}, the compiled side takes a C-contiguous "
                             f"{dtype} array of {ndims[i]} dimensions")  # fmt: skip
        tab[i, 0] = a.ctypes.data
        tab[i, 1 : 1 + a.ndim] = a.shape
    return tab.reshape(-1)


def _pointer(dtype, ctype):
    if config.DISABLE_JIT:  # the same source run by Python (NUMBA_DISABLE_JIT=1): the address and its C type

        def address_and_type(address):  # what _carray below takes
            return int(address), ctype

        return address_and_type

    @intrinsic
    def at(typingctx, address):
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    return at


if config.DISABLE_JIT:

    @functools.lru_cache(maxsize=4096)
    def _carray(pointer, shape):
        """A NumPy view of ``shape`` over the memory at the address, as ``numba.carray`` makes one (which from Python
        is about 50 us a call: the step API rebuilds its 17 arrays every step). A view reads the memory where it
        is, so one made before is the same view."""
        address, ctype = pointer
        return np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(ctype)), tuple(int(n) for n in shape))

else:
    _carray = carray


f64_at = _pointer(types.float64, ctypes.c_double)  # f64_at(address): a float64 pointer, for numba.carray
i64_at = _pointer(types.int64, ctypes.c_int64)  # i64_at(address): an int64 pointer


@allocating_leaf
def vector(tab, i):
    """The table's float64 array ``i`` of one dimension, over its owner's memory."""
    return _carray(f64_at(tab[WIDTH * i]), (tab[WIDTH * i + 1],))


@allocating_leaf
def matrix(tab, i):
    """The table's float64 array ``i`` of two dimensions."""
    return _carray(f64_at(tab[WIDTH * i]), (tab[WIDTH * i + 1], tab[WIDTH * i + 2]))


@allocating_leaf
def block(tab, i):
    """The table's float64 array ``i`` of three dimensions."""
    return _carray(f64_at(tab[WIDTH * i]), (tab[WIDTH * i + 1], tab[WIDTH * i + 2], tab[WIDTH * i + 3]))


@allocating_leaf
def int_vector(tab, i):
    """The table's int64 array ``i`` of one dimension."""
    return _carray(i64_at(tab[WIDTH * i]), (tab[WIDTH * i + 1],))
