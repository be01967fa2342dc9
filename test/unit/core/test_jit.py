"""Tests of the kernels' per-process choice between compiled code and Python."""

import subprocess
import sys
import textwrap

from hvi_ros.core import _jit, closed_loop
import numpy as np
import pytest

needs_numba = pytest.mark.skipif(not _jit.JIT_AVAILABLE, reason='numba is not available')


def _run_in_python(script):
    """Run a script in a fresh interpreter; return its stdout."""
    result = subprocess.run([sys.executable, '-c', textwrap.dedent(script)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


@needs_numba
def test_a_kernel_calling_kernels_compiles_with_them():
    # The offline loop's kernel calls the kernel of every element.
    compiled = closed_loop._run.compiled()
    assert compiled is closed_loop._run.compiled()
    assert type(compiled).__name__ == 'CPUDispatcher'
    assert type(closed_loop.plant_step.compiled()).__name__ == 'CPUDispatcher'


def _loop_drive(python_kernels):
    """Return the drive voltages of a short offline loop run in a fresh process."""
    printed = _run_in_python(f"""
        from hvi_ros.core import _jit
        if {python_kernels}:
            _jit.use_python_kernels()
        from hvi_ros.core.closed_loop import build_loop, run_closed_loop
        from hvi_ros.core.presets import (
            CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR,
            paper_test_setpoint)
        import numpy as np
        loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                          'inverse', 'hybrid', v_start=15.0)
        dt = CALIBRATED_PLANT.dt
        y_d = paper_test_setpoint(np.arange(2000) * dt, CALIBRATED_HYSTERESIS.k_v,
                                  CALIBRATED_HYSTERESIS.y0)
        print(_jit.jit_active(), *run_closed_loop(loop, y_d, dt).v.tolist())
    """).split()
    assert printed[0] == str(not python_kernels)
    return np.array([float(value) for value in printed[1:]])


@needs_numba
def test_compiled_and_python_kernels_give_the_same_loop():
    np.testing.assert_array_equal(_loop_drive(python_kernels=True),
                                  _loop_drive(python_kernels=False))


def test_python_kernels_keep_numba_out_of_the_process():
    loaded = _run_in_python("""
        import sys
        from hvi_ros.core import _jit, closed_loop
        _jit.use_python_kernels()
        from hvi_ros.core.closed_loop import build_loop
        from hvi_ros.core.presets import (
            CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR)
        loop = build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, CALIBRATED_HYSTERESIS, DEFAULT_PI,
                          'inverse', 'hybrid', v_start=15.0)
        loop.plant.step(loop.law.step(1e-6, loop.feedforward.step(1e-6),
                                      loop.sensor.step(1e-6), True))
        print(_jit.jit_active(), 'numba' in sys.modules, 'llvmlite' in sys.modules)
    """)
    assert loaded == 'False False False'


@needs_numba
def test_numba_is_imported_at_the_first_compiled_call_only():
    loaded = _run_in_python("""
        import sys
        from hvi_ros.core.bouc_wen import simulate_hysteresis
        from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
        before = 'numba' in sys.modules
        simulate_hysteresis([0.0, 1.0], CALIBRATED_HYSTERESIS)
        print(before, 'numba' in sys.modules)
    """)
    assert loaded == 'False True'
