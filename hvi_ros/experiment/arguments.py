"""The command-line option and the progress output that the experiment's commands share."""

import os
import sys

__all__ = ['add_domain_argument', 'progress']


def add_domain_argument(parser):
    """Add ``--domain-id``, the ROS domain of the command's graph, to ``parser``."""
    parser.add_argument('--domain-id', type=int,
                        default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0),
                        help='ROS domain of the graph (default: $ROS_DOMAIN_ID or 0)')


def progress(quiet):
    """Return ``say(line)``, which prints a progress line to stderr unless ``quiet``."""
    def say(line):
        if not quiet:
            print(line, file=sys.stderr, flush=True)
    return say
