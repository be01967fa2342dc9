"""
Optional numba compilation of the per-sample kernels, decided per process.

Compiled or as Python, a kernel gives the same results; Python without
numba, with ``HVI_ROS_NO_JIT`` set, or after :func:`use_python_kernels`.
"""

import importlib
import importlib.util
import os
import types

__all__ = ['JIT_AVAILABLE', 'Kernel', 'jit_active', 'njit', 'use_python_kernels']

JIT_AVAILABLE = (not os.environ.get('HVI_ROS_NO_JIT')
                 and importlib.util.find_spec('numba') is not None)
"""Whether kernels can be compiled in this process (numba importable, not disabled)."""

_compile = JIT_AVAILABLE


def use_python_kernels():
    """Run every kernel of this process as Python from now on; numba stays unloaded."""
    global _compile
    _compile = False


def jit_active():
    """
    Tell whether kernel calls of this process run compiled code.

    Returns
    -------
    bool
        False without numba or after :func:`use_python_kernels`.

    """
    return _compile


class Kernel:
    """
    A kernel function that runs compiled or as Python; ``py_func`` is the Python one.

    Parameters
    ----------
    function : callable
        The kernel as Python.

    """

    def __init__(self, function):
        self.py_func = function
        self.__name__ = function.__name__
        self.__qualname__ = function.__qualname__
        self.__doc__ = function.__doc__
        self.__module__ = function.__module__
        self._compiled = None

    def __call__(self, *args):
        if _compile:
            return (self._compiled or self.compiled())(*args)
        return self.py_func(*args)

    def compiled(self):
        """Return the numba dispatcher, compiling it and its callees at the first call."""
        if self._compiled is None:
            numba = importlib.import_module('numba')
            function = self.py_func
            # numba resolves the names a kernel calls in its globals: in a
            # copy of them, every kernel it calls stands as its dispatcher.
            names = dict(function.__globals__)
            for name in function.__code__.co_names:
                if isinstance(names.get(name), Kernel):
                    names[name] = names[name].compiled()
            copy = types.FunctionType(function.__code__, names, function.__name__,
                                      function.__defaults__, function.__closure__)
            copy.__qualname__ = function.__qualname__
            self._compiled = numba.njit(cache=True, nogil=True)(copy)
        return self._compiled


def njit(function):
    """
    Mark a function as a kernel, compiled with numba where that is on.

    Parameters
    ----------
    function : callable
        Of floats, float64 arrays, ``math``, numpy scalars and other kernels.

    Returns
    -------
    Kernel
        The kernel, called like ``function``.

    """
    return Kernel(function)
