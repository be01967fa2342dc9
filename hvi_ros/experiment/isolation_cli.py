"""
hvi-isolation: the example platform's outer isolation loop, three ways, through the ROS graph.

Compares hybrid, open-loop and passive legs at each floor tone.
"""

import argparse
from pathlib import Path
import sys
import time

from hvi_ros.experiment.arguments import add_domain_argument, progress
from hvi_ros.experiment.isolation_graph import IsolationGraphError, run_isolation_graph
from hvi_ros.experiment.isolation_report import (
    attenuation_table, format_table, margin_verdict, measured_latency, write_outputs,
)
from hvi_ros.ros.config_file import node_specs
from hvi_ros.ros.lifecycle_client import LifecycleError
from hvi_ros.ros.platform_description import load_platform
import yaml

__all__ = ['DEFAULT_PLATFORM_FILE', 'main', 'payload_values']

DEFAULT_PLATFORM_FILE = Path(__file__).resolve().parents[2] / 'config' / 'hvi_platform.yaml'
"""The example platform, in a checkout (installed: share/hvi_ros/config)."""


def payload_values(platform):
    """Return the payload simulator's parameters as the platform's outer-loop files set them."""
    values = {spec.name: spec.default for spec in node_specs('payload_simulator')}
    for path in platform.outer_loop_params_files():
        document = yaml.safe_load(path.read_text()) or {}
        for key in ('/**', '/**/payload_simulator'):
            values.update((name, value) for name, value in document.get(key, {}).get(
                'ros__parameters', {}).items() if name in values)
    return values


def _installed_platform_file():
    if DEFAULT_PLATFORM_FILE.is_file():
        return DEFAULT_PLATFORM_FILE
    prefix = Path(sys.prefix) / 'share' / 'hvi_ros' / 'config' / 'hvi_platform.yaml'
    return prefix


def main(argv=None):
    """Run ``hvi-isolation`` on ``argv``; return 0, 1 if the graph failed, 2 on a usage error."""
    parser = argparse.ArgumentParser(prog='hvi-isolation', description=__doc__.split('\n')[1])
    parser.add_argument('--platform-file', default=None,
                        help='platform description (default: the three-leg example)')
    parser.add_argument('--output', default='results/isolation',
                        help='output folder (default results/isolation)')
    add_domain_argument(parser)
    parser.add_argument('--window', type=float, default=8.0,
                        help='seconds recorded of each way (default 8)')
    parser.add_argument('--settle', type=float, default=3.0,
                        help='seconds of settling before each window (default 3)')
    parser.add_argument('--quiet', action='store_true', help='print no progress')
    args = parser.parse_args(argv)
    try:
        platform = load_platform(args.platform_file or _installed_platform_file())
    except ValueError as error:
        parser.error(str(error))
    if platform.outer_loop_params_file is None:
        parser.error('the platform file has no outer_loop')
    if not args.window > 0.0 or not args.settle >= 0.0:
        parser.error('--window must be > 0 s and --settle >= 0 s')
    say = progress(args.quiet)
    started = time.monotonic()
    payload = payload_values(platform)
    tones = payload['floor_frequencies_hz']
    try:
        result = run_isolation_graph(
            platform, args.domain_id, say,
            lambda so_far: measured_latency(so_far, tones, payload['floor_amplitudes_m']),
            args.settle, args.window)
    except (IsolationGraphError, LifecycleError) as error:
        print(f'hvi-isolation: error: {error}', file=sys.stderr)
        return 1
    table = attenuation_table(result, tones, payload['natural_frequency_hz'],
                              payload['damping_ratio'])
    write_outputs(args.output, table, result, args.window)
    print(format_table(table))
    print(f'latency of the outer loop, measured end to end and predicted across: '
          f'{table["latency_s"] * 1e3:.1f} ms ({table["latency_s"] * table["rate_hz"]:.2f} '
          f'samples at {table["rate_hz"]:g} Hz)')
    better, finding = margin_verdict(table)
    print(finding)
    print(f'written to {args.output}/ in {time.monotonic() - started:.1f} s')
    return 0 if better else 1


if __name__ == '__main__':
    sys.exit(main())
