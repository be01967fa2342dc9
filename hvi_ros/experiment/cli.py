"""
The paper's experiment, end to end: identify, compensate, compare (Table 1).

``hvi-experiment`` (``make demo``) runs:

1. an identification run: the uncompensated stack driven by a 10 Hz sine
   over most of the amplifier range, measured by the noisy sensor;
2. identification of the Bouc-Wen parameters from that record (the paper's
   analytical method, refined by a nonlinear fit of the whole output);
3. the paper's 60 Hz test with the identified model, for every run of
   :data:`hvi_ros.experiment.design.EXPERIMENT_ROWS`;
4. ``table1.json``, ``table1.md`` and figures into the output folder.

With ``--offline`` the runs use the offline loop
(:mod:`hvi_ros.experiment.offline`); by default they run through the ROS
graph (:mod:`hvi_ros.experiment.graph`), each node its own process, recorded
to rosbag2 bags.
"""

import argparse
import os
import sys
import time

from hvi_ros.experiment.design import IDENTIFICATION_DRIVE
from hvi_ros.experiment.offline import run_offline
from hvi_ros.experiment.report import format_table, write_outputs

__all__ = ['main']


def main(argv=None):
    """
    Run the experiment from the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.

    """
    parser = argparse.ArgumentParser(prog='hvi-experiment', description=__doc__.split('\n')[1])
    parser.add_argument('--output', default='results', help='output folder (default results)')
    parser.add_argument('--offline', action='store_true',
                        help='use the offline loop instead of the ROS graph')
    parser.add_argument('--domain-id', type=int,
                        default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0),
                        help='ROS domain of the graph (default: $ROS_DOMAIN_ID or 0)')
    parser.add_argument('--quiet', action='store_true', help='print no progress')
    args = parser.parse_args(argv)

    def say(line):
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    started = time.monotonic()
    if args.offline:
        results, source = run_offline(say), 'offline loop'
    else:
        from hvi_ros.experiment.graph import run_graph
        results = run_graph(args.output, IDENTIFICATION_DRIVE, say, args.domain_id)
        source = 'ROS 2 graph, one process per node, lockstep over DDS, recorded to bags'
    write_outputs(args.output, results, source)
    print(format_table(results['rows']))
    if 'lockstep_vs_offline' in results:
        print('lockstep ROS graph against the offline loop: largest relative difference of '
              f'the drive voltage {results["lockstep_vs_offline"]:.1e}')
    print(f'written to {args.output}/ in {time.monotonic() - started:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
