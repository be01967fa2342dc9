"""
Optional numba compilation of the per-sample kernels.

Kernels are plain Python functions over floats and float64 arrays. When numba
is importable they are compiled (and cached on disk); otherwise, or when the
environment variable ``HVI_ROS_NO_JIT`` is set to a non-empty value, they run
as ordinary Python with the same results.
"""

import os

__all__ = ['JIT_ENABLED', 'njit']

try:
    if os.environ.get('HVI_ROS_NO_JIT'):
        raise ImportError('disabled by HVI_ROS_NO_JIT')
    import numba
except ImportError:
    numba = None

JIT_ENABLED = numba is not None


def njit(function):
    """
    Compile a kernel with numba when available, else return it unchanged.

    Parameters
    ----------
    function : callable
        A function using only floats, float64 arrays, ``math`` and numpy
        scalar operations.

    Returns
    -------
    callable
        The compiled kernel, or ``function`` itself.

    """
    if numba is None:
        return function
    return numba.njit(cache=True, nogil=True)(function)
