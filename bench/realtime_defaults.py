"""
Real time with the defaults: the five loop nodes at each rate, as a user with a stage starts them.

For each rate (500, 1000 and 2000 Hz, and the built-in default, no rate given) the plant,
sensor, reference, compensator and controller run as five processes with
``time_mode: realtime`` and nothing else set, once in hybrid mode and once with
``mode: feedforward``. After a settling time an observer in this process keeps, over a
window: the drive voltages, the share of them at 0 V or 150 V, the worst diagnostics
level of every node, and the setpoint and the true output by their publishers' source
stamps, one clock: each output is scored against the setpoint interpolated at its own
stamp, eqs. (22)-(23). How fast the integral removes an offset is simulated, not measured
here (``test/unit/core/test_gain_rule.py``): on a moving setpoint the tracking error hides it.

Run ``python bench/realtime_defaults.py [--quick] [--rates 500,1000]``; the ROS domain is
``HVI_BENCH_DOMAIN_ID`` (see ``benchlib.ros``).
"""

import argparse
import time

from benchlib.ros import enter_bench_domain
from diagnostic_msgs.msg import DiagnosticArray
from hvi_ros.core.metrics import max_error, nonlinearity_pct
from hvi_ros.ros.graph_processes import GRAPH_NODES, NodeProcess
import numpy as np
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

LIMITS_V = (0.0, 150.0)
SIZES = {False: {'settle': 6.0, 'window': 5.0}, True: {'settle': 4.0, 'window': 3.0}}


def _observe(node, seconds):
    """Spin ``node`` for ``seconds`` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)


def run(env, rate, mode, size):
    """Return the figures of one run of the five nodes."""
    common = {'time_mode': 'realtime', **({'sample_rate_hz': rate} if rate else {})}
    processes = [NodeProcess(name, env, parameters={
        **common, **({'mode': mode} if name == 'hybrid_controller' else {})})
        for name in GRAPH_NODES]
    node = Node('realtime_defaults_observer')
    kept = {topic: [] for topic in ('drive_voltage', 'displacement_setpoint', 'displacement')}
    levels = {}
    for topic, series in kept.items():
        node.create_subscription(
            Float64, topic, lambda msg, info, series=series: series.append(
                (info['source_timestamp'], msg.data)), 10000)

    def on_diagnostics(msg):
        for status in msg.status:
            if ord(status.level) > levels.get(status.name, (-1, ''))[0]:
                levels[status.name] = (ord(status.level), status.message)

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    try:
        _observe(node, size['settle'])
        for series in kept.values():
            series.clear()
        levels.clear()
        _observe(node, size['window'])
        window = {topic: np.array(series) for topic, series in kept.items()}
        silent = [topic for topic, series in window.items() if len(series) < 2]
        if silent:
            raise RuntimeError(f'no {", ".join(silent)} in the window; the plant log:\n'
                               + processes[0].stderr()[-1500:])
        figures = _score(window, rate)
        figures['worst level'] = max((level for level, _ in levels.values()), default=-1)
        figures['errors'] = sorted(f'{name}: {message}' for name, (level, message)
                                   in levels.items() if level >= 2)
    finally:
        node.destroy_node()
        for process in processes:
            process.stop()
            process.close()
    return figures


def _score(window, rate):
    drive = window['drive_voltage']
    setpoint, output = window['displacement_setpoint'], window['displacement']
    seconds = (drive[-1, 0] - drive[0, 0]) * 1e-9
    at_limit = np.mean((drive[:, 1] <= LIMITS_V[0]) | (drive[:, 1] >= LIMITS_V[1]))
    inside = (output[:, 0] >= setpoint[0, 0]) & (output[:, 0] <= setpoint[-1, 0])
    y_a = output[inside, 1]
    y_d = np.interp(output[inside, 0], setpoint[:, 0], setpoint[:, 1])
    return {'rate': (len(drive) - 1) / seconds, 'at limit': float(at_limit),
            'amplitude': 0.5 * (setpoint[:, 1].max() - setpoint[:, 1].min()),
            'max error': max_error(y_d, y_a), 'nonlinearity': nonlinearity_pct(y_d, y_a)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--rates', default='500,1000,2000,default')
    args = parser.parse_args()
    env = enter_bench_domain()
    rclpy.init()
    size = SIZES[args.quick]
    print('| rate asked | achieved [Hz] | mode | drive at a limit [%] | worst diagnostics | '
          'setpoint amplitude [um] | max error [um] | non-linearity [%] |')
    print('| --- | ---: | --- | ---: | --- | ---: | ---: | ---: |')
    try:
        for text in args.rates.split(','):
            rate = None if text == 'default' else float(text)
            for mode in ('hybrid', 'feedforward'):
                f = run(env, rate, mode, size)
                level = {-1: 'none', 0: 'OK', 1: 'WARN', 2: 'ERROR'}[min(f['worst level'], 2)]
                if f['errors']:
                    level += ' (' + ', '.join(f['errors']) + ')'
                print(f'| {text} | {f["rate"]:.0f} | {mode} | {100 * f["at limit"]:.2f} | '
                      f'{level} | {f["amplitude"] * 1e6:.3f} | {f["max error"] * 1e6:.4f} | '
                      f'{f["nonlinearity"]:.3f} |', flush=True)
    finally:
        rclpy.shutdown()


if __name__ == '__main__':
    main()
