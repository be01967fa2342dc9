"""
Speed of the hvi_ros core: Bouc-Wen kernel, offline closed loop, step objects.

Figures, all for the paper's test drive (60 Hz, 15 V to 105 V) at 10 kHz:

* the Bouc-Wen model alone (``simulate_hysteresis``);
* the offline closed loop (``run_closed_loop``: plant, sensor, inverse
  feedforward, PI), as one compiled loop;
* the step objects called from Python once per sample, as a node does;

each in samples per second, best of several repeats. Baselines, measured in
the same run: a straightforward ``scipy.integrate.solve_ivp`` (RK45)
integration of the same model in time, at a tolerance that makes its error
against a fine-step reference comparable to the kernel's, and the same
kernels run as plain Python (``HVI_ROS_NO_JIT=1``, in a subprocess). Then
the cost per sample against the run length, and where the loop's time goes.

Run ``python bench/core_speed.py [--quick] [--json PATH]``.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

from benchlib.kernels import (
    dependent_powers, feedforward_only, law_only, plant_only, sensor_only,
)
from benchlib.report import (
    cpu_time, format_count, format_ratio, format_seconds, machine, print_table, ratio,
    run_benchmark,
)
from hvi_ros.core._jit import JIT_AVAILABLE
from hvi_ros.core.bouc_wen import DEFAULT_MAX_DV, simulate_hysteresis
from hvi_ros.core.closed_loop import build_loop, run_closed_loop
from hvi_ros.core.presets import (
    CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI, DEFAULT_SENSOR, PAPER_TEST,
)
import numpy as np
from scipy.integrate import solve_ivp

DT = 1e-4
"""Sample period of every run [s] (10 kHz)."""

TARGET_LOOP_RATE = 1e6
"""Target of the offline closed loop [samples/s]."""

MODEL = CALIBRATED_HYSTERESIS
V_START = 15.0
# Index of max_dv in the plant's and the feedforward's coefficient arrays
# (documented layout: [k_v, A, beta, gamma, n, y0, max_dv, ...]).
MAX_DV_INDEX = 6
RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)

BUDGET = {False: 0.3, True: 0.1}
"""Least CPU time spent on each timed figure [s], by ``--quick``."""

SIZES = {
    False: {'growth': (10 ** 4, 10 ** 5, 10 ** 6), 'pure': 20000,
            'ivp': 10000, 'window': 2000, 'profile': 10 ** 5, 'repeats': 3},
    True: {'growth': (10 ** 4, 10 ** 5), 'pure': 5000, 'ivp': 2000,
           'window': 1000, 'profile': 20000, 'repeats': 2},
}


def drive(count, refine=1):
    """
    Return the paper's test drive sampled at 10 kHz (or finer).

    Parameters
    ----------
    count : int
        Number of 10 kHz samples.
    refine : int, optional
        Samples per 10 kHz interval; the last sample is at ``(count - 1) DT``.

    Returns
    -------
    t : numpy.ndarray
        Times [s].
    v : numpy.ndarray
        Voltage ``v_mean - v_amplitude cos(2 pi f t)`` [V].

    """
    t = np.arange((count - 1) * refine + 1) * (DT / refine)
    phase = 2.0 * math.pi * PAPER_TEST['frequency_hz'] * t
    return t, PAPER_TEST['v_mean'] - PAPER_TEST['v_amplitude'] * np.cos(phase)


def new_loop():
    """
    Build the benchmarked loop at rest: calibrated plant, inverse, hybrid.

    Returns
    -------
    LoopElements
        Plant, sensor, inverse feedforward and hybrid law.

    """
    return build_loop(CALIBRATED_PLANT, DEFAULT_SENSOR, MODEL, DEFAULT_PI, 'inverse', 'hybrid',
                      v_start=V_START)


def setpoint(count):
    """
    Return the setpoint of the test: the linear image of the drive.

    Parameters
    ----------
    count : int
        Number of samples.

    Returns
    -------
    numpy.ndarray
        ``k_v v(t) + y0`` [m].

    """
    return MODEL.k_v * drive(count)[1] + MODEL.y0


def run_step_objects(elements, y_d):
    """
    Run the loop by calling each step object once per sample from Python.

    This is the per-sample work of the ROS nodes, without the messaging.

    Parameters
    ----------
    elements : LoopElements
        The loop, from :func:`new_loop`.
    y_d : numpy.ndarray
        Setpoint [m].

    Returns
    -------
    numpy.ndarray
        Drive voltage at each sample [V].

    """
    feedforward, sensor = elements.feedforward.step, elements.sensor.step
    law, plant = elements.law.step, elements.plant.step
    y = float(elements.plant.state[3])
    out = np.empty(len(y_d))
    for k, target in enumerate(y_d.tolist()):
        v_ff = feedforward(target)
        v = law(target, v_ff, sensor(y))
        y = plant(v)
        out[k] = v
    return out


def time_paths(count, repeats, step_count=None, budget=0.0):
    """
    Time the three core paths over runs of a given length.

    Parameters
    ----------
    count : int
        Samples of the Bouc-Wen and closed-loop runs.
    repeats : int
        Timed repeats; the best is kept.
    step_count : int, optional
        Samples of the step-object run; defaults to ``count``.
    budget : float, optional
        Least CPU time spent on each path [s].

    Returns
    -------
    dict
        Seconds per sample of ``bouc_wen``, ``closed_loop`` and
        ``step_objects``.

    """
    step_count = count if step_count is None else step_count
    v = drive(count)[1]
    y_d, y_d_steps = setpoint(count), setpoint(step_count)
    return {
        'bouc_wen': cpu_time(lambda: simulate_hysteresis(v, MODEL), repeats,
                             budget=budget) / count,
        'closed_loop': cpu_time(lambda elements: run_closed_loop(elements, y_d, DT),
                                repeats, new_loop, budget) / count,
        'step_objects': cpu_time(lambda elements: run_step_objects(elements, y_d_steps),
                                 repeats, new_loop, budget) / step_count,
    }


def warm_up():
    """Compile (or load from the cache) every kernel before timing."""
    time_paths(50, 1)
    run_closed_loop(new_loop(), setpoint(50), DT)


def pure_python(count, repeats):
    """
    Time the paths with the kernels as plain Python, in a subprocess.

    Parameters
    ----------
    count : int
        Samples per run.
    repeats : int
        Timed repeats.

    Returns
    -------
    dict
        Seconds per sample by path, as :func:`time_paths`.

    Raises
    ------
    RuntimeError
        If the subprocess fails.

    """
    env = dict(os.environ, HVI_ROS_NO_JIT='1')
    command = [sys.executable, os.path.abspath(__file__), '--pure-python', str(count),
               '--repeats', str(repeats)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f'pure-Python run failed:\n{done.stderr}')
    return json.loads(done.stdout.strip().splitlines()[-1])


def solve_ivp_hysteresis(t, rtol, method='RK45', atol=None):
    """
    Integrate the model in time with ``solve_ivp``: the baseline.

    ``dz/dt = dv/dt (A - (gamma + beta sgn(dv/dt z)) |z|^n)`` with the
    analytic sine drive, output at the sample times.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, from 0 [s].
    rtol : float
        Relative tolerance.
    method : str, optional
        Integrator of ``solve_ivp``.
    atol : float, optional
        Absolute tolerance [m]; defaults to ``rtol`` times 1 um.

    Returns
    -------
    numpy.ndarray
        ``z`` at the sample times [m].

    """
    omega = 2.0 * math.pi * PAPER_TEST['frequency_hz']
    rate = PAPER_TEST['v_amplitude'] * omega
    a, beta, gamma, n = MODEL.A, MODEL.beta, MODEL.gamma, MODEL.n

    def rhs(time_s, z):
        dv = rate * math.sin(omega * time_s)
        branch = 1.0 if dv * z[0] >= 0.0 else -1.0
        return [dv * (a - (gamma + beta * branch) * abs(z[0]) ** n)]

    atol = rtol * 1e-6 if atol is None else atol
    solution = solve_ivp(rhs, (t[0], t[-1]), [0.0], method=method, t_eval=t, rtol=rtol,
                         atol=atol)
    return solution.y[0]


def accuracy(window):
    """
    Compare the kernel and ``solve_ivp`` with a fine-step reference.

    The reference integrates the drive sampled 50 times finer with 1 mV
    sub-steps, which also resolves the drive's turning points between the
    10 kHz samples; a DOP853 run at ``rtol = 1e-13`` checks it.

    Parameters
    ----------
    window : int
        Samples compared.

    Returns
    -------
    dict
        ``kernel_error`` (against the reference), ``kernel_integration_error``
        (against the same 10 kHz path at 1 mV sub-steps), ``reference_check``
        (reference against DOP853), ``max_z`` and ``ivp``: a list of
        ``(rtol, error, samples per second)`` [m, m, m, m, 1/s].

    """
    refine = 50
    t, v = drive(window)
    reference = simulate_hysteresis(drive(window, refine)[1], MODEL, max_dv=1e-3)[::refine]
    kernel = simulate_hysteresis(v, MODEL)
    check = solve_ivp_hysteresis(t, 1e-13, method='DOP853', atol=1e-20)
    rows = []
    for rtol in RTOLS:
        start = time.thread_time()
        z = solve_ivp_hysteresis(t, rtol)
        rows.append((rtol, float(np.max(np.abs(z - reference))),
                     window / (time.thread_time() - start)))
    return {
        'kernel_error': float(np.max(np.abs(kernel - reference))),
        'kernel_integration_error': float(np.max(np.abs(
            kernel - simulate_hysteresis(v, MODEL, max_dv=1e-3)))),
        'reference_check': float(np.max(np.abs(check - reference))),
        'max_z': float(np.max(np.abs(reference))), 'ivp': rows,
    }


def _call_each(step, *columns):
    for args in zip(*columns):
        step(*args)


def profile(count, repeats, budget):
    """
    Split the loop's time between its kernels, compiled and from Python.

    Each kernel is run alone on the inputs it saw in a full closed-loop run,
    from the same initial state: in a compiled loop, and as its step object
    called from a Python loop.

    Parameters
    ----------
    count : int
        Samples.
    repeats : int
        Fewest timed repeats.
    budget : float
        Least CPU time spent on each figure [s].

    Returns
    -------
    dict
        ``compiled`` and ``python``: seconds per sample by kernel (and for
        the whole loop, compiled); ``rk4_steps``: RK4 sub-steps per sample
        of the plant and the feedforward; ``power_latency``: seconds per
        dependent ``x ** n``; ``max_dv``: by sub-step [V], seconds per
        sample of the loop, the hysteresis error along the loop's drive [m]
        and the feedforward voltage error [V], both against 1 mV sub-steps.

    """
    y_d = setpoint(count)
    noise = new_loop().sensor.draw_noise(count)
    run = run_closed_loop(new_loop(), y_d, DT, noise=noise)
    y_true = run.y_a
    out = np.empty(count)

    def alone(kernel, arrays):
        return cpu_time(lambda parts: kernel(*arrays(parts)), repeats, new_loop,
                        budget) / count

    compiled = {
        'inverse feedforward': alone(feedforward_only, lambda e: (
            e.feedforward.state, e.feedforward.coeffs, y_d, out)),
        'sensor': alone(sensor_only, lambda e: (e.sensor.state, e.sensor.coeffs, y_true,
                                                noise)),
        'hybrid law + PI': alone(law_only, lambda e: (
            e.law.state, e.law.coeffs, e.law.pi.state, e.law.pi.coeffs, y_d, run.v_ff,
            run.y_m)),
        'plant': alone(plant_only, lambda e: (e.plant.state, e.plant.coeffs, run.v)),
        'whole loop': alone(run_closed_loop, lambda e: (e, y_d, DT, None, noise)),
    }
    columns = {name: values.tolist() for name, values in (
        ('y_d', y_d), ('y', y_true), ('v_ff', run.v_ff), ('y_m', run.y_m), ('v', run.v))}
    python = {
        'inverse feedforward': alone(_call_each, lambda e: (
            e.feedforward.step, columns['y_d'])),
        'sensor': alone(_call_each, lambda e: (e.sensor.step, columns['y'])),
        'hybrid law + PI': alone(_call_each, lambda e: (
            e.law.step, columns['y_d'], columns['v_ff'], columns['y_m'])),
        'plant': alone(_call_each, lambda e: (e.plant.step, columns['v'])),
    }
    max_dv = CALIBRATED_PLANT.coeffs()[MAX_DV_INDEX]
    dv = np.abs(np.diff(np.concatenate([[V_START], run.v])))
    dy = np.abs(np.diff(np.concatenate([[MODEL.k_v * V_START + MODEL.y0], y_d])))
    # Lower bounds: step_limit shortens sub-steps where the loop is stiff.
    rk4_steps = {'plant': float(np.mean(np.ceil(dv / max_dv))),
                 'inverse feedforward': float(np.mean(np.ceil(dy / (MODEL.k_v * max_dv))))}
    dependent_powers(10, MODEL.n)
    powers = 10 ** 6
    power_latency = cpu_time(lambda: dependent_powers(powers, MODEL.n), repeats) / powers

    def with_max_dv(step):
        parts = new_loop()
        parts.plant.coeffs[MAX_DV_INDEX] = step
        parts.feedforward.coeffs[MAX_DV_INDEX] = step
        return parts

    def feedforward_voltage(step):
        parts = with_max_dv(step)
        feedforward_only(parts.feedforward.state, parts.feedforward.coeffs, y_d, out)
        return out.copy()

    fine_z = simulate_hysteresis(run.v, MODEL, v0=V_START, max_dv=1e-3)
    fine_v_ff = feedforward_voltage(1e-3)
    larger = {}
    for step in sorted({float(max_dv), 0.5, 1.0, 2.0, 4.0}):
        seconds = cpu_time(lambda parts: run_closed_loop(parts, y_d, DT, noise=noise),
                           repeats, lambda: with_max_dv(step), budget) / count
        z = simulate_hysteresis(run.v, MODEL, v0=V_START, max_dv=step)
        larger[float(step)] = (seconds, float(np.max(np.abs(z - fine_z))),
                               float(np.max(np.abs(feedforward_voltage(step) - fine_v_ff))))
    return {'compiled': compiled, 'python': python, 'rk4_steps': rk4_steps,
            'power_latency': power_latency, 'max_dv': larger}


def print_throughput(top, pure, accuracy_report, ivp_rate, ivp_rtol, ivp_error):
    """
    Print the samples per second of each path against its baselines.

    Parameters
    ----------
    top : dict
        Seconds per sample by path, compiled.
    pure : dict
        The same with the kernels as plain Python.
    accuracy_report : dict
        From :func:`accuracy`.
    ivp_rate : float
        Samples per second of the baseline.
    ivp_rtol : float
        Its relative tolerance.
    ivp_error : float
        Its error against the reference [m].

    """
    names = {'bouc_wen': 'Bouc-Wen alone (simulate_hysteresis)',
             'closed_loop': 'offline closed loop (run_closed_loop)',
             'step_objects': 'step objects called from Python'}
    rows = []
    for key, name in names.items():
        rate = 1.0 / top[key]
        pure_rate = 1.0 / pure[key]
        error = accuracy_report['kernel_error'] if key == 'bouc_wen' else None
        rows.append([name, format_count(rate), format_ratio(ratio(rate, ivp_rate)),
                     format_count(pure_rate), format_ratio(ratio(rate, pure_rate)),
                     '-' if error is None else f'{error:.2e}'])
    rows.append([f'baseline: solve_ivp RK45, rtol={ivp_rtol:g}', format_count(ivp_rate),
                 '1x', '-', '-', f'{ivp_error:.2e}'])
    print_table('Throughput, 60 Hz 15-105 V drive at 10 kHz (compiled kernels: '
                + ('numba' if JIT_AVAILABLE else 'NONE, numba unavailable') + ')',
                ['path', 'samples/s', 'vs solve_ivp (Bouc-Wen)', 'pure Python samples/s',
                 'vs pure Python', 'max abs z error [m]'], rows)


def print_accuracy(report, ivp_rtol):
    """
    Print the errors of the kernel and of solve_ivp against the reference.

    Parameters
    ----------
    report : dict
        From :func:`accuracy`.
    ivp_rtol : float
        The tolerance chosen for the baseline.

    """
    rows = [[f'kernel, default sub-steps (at most {DEFAULT_MAX_DV:g} V), 10 kHz samples',
             f'{report["kernel_error"]:.2e}',
             format_ratio(ratio(report['kernel_error'], report['max_z'])), '-'],
            ['kernel, integration error alone (same samples, 1 mV sub-steps)',
             f'{report["kernel_integration_error"]:.2e}',
             format_ratio(ratio(report['kernel_integration_error'], report['max_z'])), '-']]
    for rtol, error, rate in report['ivp']:
        mark = ' (baseline)' if rtol == ivp_rtol else ''
        rows.append([f'solve_ivp RK45, rtol={rtol:g}{mark}', f'{error:.2e}',
                     format_ratio(ratio(error, report['max_z'])), format_count(rate)])
    print_table(
        f'Accuracy against the fine-step reference (max abs z = {report["max_z"]:.3e} m; '
        f'reference vs DOP853 rtol=1e-13: {report["reference_check"]:.1e} m)',
        ['integration', 'max abs z error [m]', 'relative to max abs z', 'samples/s'], rows)


def print_growth(growth):
    """
    Print the cost per sample against the run length.

    Parameters
    ----------
    growth : dict
        Run length -> seconds per sample by path.

    """
    sizes = sorted(growth)
    first = growth[sizes[0]]
    rows = []
    for size in sizes:
        row = [f'{size:.0e}']
        for key in ('bouc_wen', 'closed_loop', 'step_objects'):
            row += [format_seconds(growth[size][key]),
                    format_ratio(ratio(growth[size][key], first[key]))]
        rows.append(row)
    print_table(f'Cost per sample against run length (ratio to N = {sizes[0]:.0e})',
                ['N', 'Bouc-Wen', 'ratio', 'closed loop', 'ratio', 'step objects', 'ratio'],
                rows)


def print_profile(report):
    """
    Print where the loop spends its time, and the effect of larger sub-steps.

    Parameters
    ----------
    report : dict
        From :func:`profile`.

    """
    loop_seconds = report['compiled']['whole loop']
    steps = report['rk4_steps']
    rows = []
    for name, seconds in report['compiled'].items():
        rk4 = steps.get(name)
        rows.append([name, format_seconds(seconds),
                     format_ratio(ratio(seconds, loop_seconds)),
                     '-' if rk4 is None else f'{rk4:.2f}',
                     '-' if rk4 is None else format_seconds(seconds / rk4),
                     format_seconds(report['python'].get(name))])
    print_table('Profile: each kernel alone on the inputs of a full run; '
                f'one dependent x**n takes {format_seconds(report["power_latency"])}',
                ['kernel', 'compiled, per sample', 'share of loop',
                 'RK4 sub-steps/sample (at least)', 'per RK4 sub-step',
                 'step object from Python, per call'], rows)
    smallest = min(report['max_dv'])
    base = report['max_dv'][smallest][0]
    rows = [[f'{step:g} V', format_count(1.0 / seconds), format_ratio(ratio(base, seconds)),
             f'{z_error:.1e}', f'{v_error:.1e}']
            for step, (seconds, z_error, v_error) in sorted(report['max_dv'].items())]
    print_table('Loop with larger integration sub-steps (max_dv of plant and feedforward; '
                'errors against 1 mV sub-steps along the same inputs)',
                ['max_dv', 'loop samples/s', f'vs {smallest:g} V', 'plant max abs z error [m]',
                 'feedforward max abs v error [V]'], rows)


def _options(parser):
    parser.add_argument('--pure-python', type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--repeats', type=int, default=None, help=argparse.SUPPRESS)


def _measure(args):
    """Time the kernels, the offline loop and the step objects; print the tables."""
    if args.pure_python is not None:
        # Subprocess of pure_python(): the kernels are plain Python here.
        print(json.dumps(time_paths(args.pure_python, args.repeats or 1)))
        return None
    sizes = SIZES[args.quick]
    repeats, budget = sizes['repeats'], BUDGET[args.quick]
    load = machine()['load_average']
    print('Figures are CPU time of this thread, best of repeats; load average at start: '
          + ('unknown' if load is None else ', '.join(f'{value:.2f}' for value in load)))
    warm_up()
    growth = {}
    for size in sizes['growth']:
        growth[size] = time_paths(size, repeats, budget=budget)
    top = growth[max(growth)]
    pure = pure_python(sizes['pure'], repeats)
    report = accuracy(sizes['window'])
    good_enough = [rtol for rtol, error, _ in report['ivp'] if error <= report['kernel_error']]
    ivp_rtol = max(good_enough) if good_enough else min(RTOLS)
    ivp_error = {rtol: error for rtol, error, _ in report['ivp']}[ivp_rtol]
    t_ivp = drive(sizes['ivp'])[0]
    ivp_rate = sizes['ivp'] / cpu_time(lambda: solve_ivp_hysteresis(t_ivp, ivp_rtol),
                                       repeats)
    print_throughput(top, pure, report, ivp_rate, ivp_rtol, ivp_error)
    print_accuracy(report, ivp_rtol)
    print_growth(growth)
    loop_rate = 1.0 / top['closed_loop']
    met = loop_rate >= TARGET_LOOP_RATE
    print(f'Target: offline closed loop >= {TARGET_LOOP_RATE:.0e} samples/s on one core: '
          f'{"MET" if met else "NOT MET"} ({loop_rate:.3e} samples/s, '
          f'{ratio(loop_rate, TARGET_LOOP_RATE):.2f} of the target)')
    results = {
        'benchmark': 'core_speed', 'quick': args.quick, 'jit': JIT_AVAILABLE,
        'seconds_per_sample': {str(size): value for size, value in growth.items()},
        'pure_python_seconds_per_sample': pure, 'accuracy': report,
        'baseline': {'rtol': ivp_rtol, 'samples_per_second': ivp_rate,
                     'error_m': ivp_error},
        'target': {'loop_samples_per_second': TARGET_LOOP_RATE, 'met': met},
    }
    if JIT_AVAILABLE:
        profile_report = profile(sizes['profile'], repeats, budget)
        print_profile(profile_report)
        results['profile'] = {
            **profile_report,
            'max_dv': {str(step): value for step, value in profile_report['max_dv'].items()},
        }
    return results


if __name__ == '__main__':
    sys.exit(run_benchmark(__doc__, _measure, _options))
