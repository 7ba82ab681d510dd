"""The one compile decorator of the package.

``error_model="numpy"``: a division by zero gives inf or NaN (IEEE) instead of raising, so
a diverging run ends with a named exit status rather than an exception deep in a kernel.
``cache=True``: compiled code is kept on disk between processes.
"""

from numba import njit

kernel = njit(cache=True, error_model="numpy")
