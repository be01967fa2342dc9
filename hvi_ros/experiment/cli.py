"""
The paper's experiment, end to end: identify, compensate, compare (Table 1).

``hvi-experiment`` runs through the ROS graph in lockstep by default, with the
offline loop with ``--offline``, and once more in real time with ``--realtime``.
"""

import argparse
import sys
import time

from hvi_ros.experiment.arguments import add_domain_argument, progress
from hvi_ros.experiment.design import IDENTIFICATION_DRIVE, REALTIME_RATE_HZ
from hvi_ros.experiment.offline import run_offline
from hvi_ros.experiment.report import format_table, write_outputs

__all__ = ['main']


def main(argv=None):
    """Run ``hvi-experiment`` on ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = argparse.ArgumentParser(prog='hvi-experiment', description=__doc__.split('\n')[1])
    parser.add_argument('--output', default='results', help='output folder (default results)')
    parser.add_argument('--offline', action='store_true',
                        help='use the offline loop instead of the ROS graph')
    add_domain_argument(parser)
    parser.add_argument('--processes', action='store_true',
                        help='run every node in a process of its own (default: the five '
                             'nodes of the loop in one process)')
    parser.add_argument('--realtime', action='store_true',
                        help='also run the test with every node in real time')
    parser.add_argument('--realtime-rate', type=float, default=REALTIME_RATE_HZ, metavar='HZ',
                        help='sample rate of the real-time runs (default %(default)g Hz; the '
                             'drive is slowed to keep its samples per cycle)')
    parser.add_argument('--quiet', action='store_true', help='print no progress')
    args = parser.parse_args(argv)
    if args.realtime and args.offline:
        parser.error('--realtime runs through the ROS graph: it excludes --offline')
    if not args.realtime_rate > 0.0:
        parser.error(f'--realtime-rate must be > 0 Hz, got {args.realtime_rate:g}')
    say = progress(args.quiet)
    started = time.monotonic()
    if args.offline:
        results, source = run_offline(say), 'offline loop'
    else:
        from hvi_ros.experiment.graph import run_graph
        results = run_graph(args.output, IDENTIFICATION_DRIVE, say, args.domain_id,
                            one_process=not args.processes)
        source = ('ROS 2 graph, ' + ('one process per node' if args.processes
                                     else 'the five nodes of the loop in one process')
                  + ', lockstep over DDS, recorded to bags')
    realtime = None
    if args.realtime:
        from hvi_ros.experiment.realtime import (
            format_realtime_table, run_realtime, write_realtime_outputs)
        realtime = run_realtime(args.output, results['model'], say, args.domain_id,
                                args.realtime_rate, one_process=not args.processes)
        write_realtime_outputs(args.output, realtime, results['model'])
    write_outputs(args.output, results, source)
    print(format_table(results['rows']))
    if 'lockstep_vs_offline' in results:
        print('lockstep ROS graph against the offline loop: largest relative difference of '
              f'the drive voltage {results["lockstep_vs_offline"]:.1e}')
    if realtime is not None:
        print(f'\nIn real time: every node at {realtime["rate_hz"]:g} Hz, the drive at '
              f'{realtime["frequency_hz"]:g} Hz (the samples per cycle of 60 Hz at 10 kHz), '
              f'the last {0.5 * realtime["cycles"]:g} of {realtime["cycles"]:g} recorded '
              'cycles, output and setpoint at the same receive time; the PI integral gain '
              f'from the loop delay measured in real time, {realtime["loop_delay_s"] * 1e3:.3f} '
              f'ms; each row the median of {realtime["runs"]} runs, and the worst')
        print(format_realtime_table(realtime['rows']))
    print(f'written to {args.output}/ in {time.monotonic() - started:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
