"""
``hvi-identify``: identify the Bouc-Wen parameters from a recorded bag.

Exit status 0 for an accepted or linear model, 1 for data that cannot
support one, a refused model or an unwritable output, 2 for a usage or bag
error; see README and docs/identification_report.md.
"""

import argparse
import json
from pathlib import Path
import sys

from hvi_ros.bags.identification_summary import format_summary
from hvi_ros.bags.identify_bag import (
    ALIGNMENTS, DEFAULT_DISPLACEMENT_TOPIC, DEFAULT_VOLTAGE_TOPIC, identify_bag, params_file,
)
from hvi_ros.bags.reader import BagError
from hvi_ros.core.identification import IdentificationError
from hvi_ros.files import unwritable_reason, write_files_atomically

__all__ = ['PROG', 'build_parser', 'main']

PROG = 'hvi-identify'

EXIT_DATA_ERROR = 1
EXIT_USAGE_ERROR = 2


class _UsageError(Exception):
    """A command-line mistake, reported in one line with status 2."""


class _Refused(Exception):
    """A model the verdict refused, reported in one line with status 1."""


class _Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one line and raise instead of exiting."""

    def error(self, message):
        raise _UsageError(f'{message} (see --help)')


def build_parser():
    """
    Return the command-line parser.

    Returns
    -------
    argparse.ArgumentParser
        Parser of ``hvi-identify``'s arguments.

    """
    parser = _Parser(prog=PROG, description='Identify the Bouc-Wen parameters of a piezo '
                     'stack from a bag of its drive voltage and measured displacement.')
    parser.add_argument('bag', metavar='BAG',
                        help='rosbag2 directory, .mcap, .db3 or ROS 1 .bag file')
    parser.add_argument('--voltage-topic', default=DEFAULT_VOLTAGE_TOPIC, metavar='T',
                        help='Float64 topic of the drive voltage [V] (default: %(default)s)')
    parser.add_argument('--displacement-topic', default=DEFAULT_DISPLACEMENT_TOPIC,
                        metavar='T', help='Float64 topic of the measured displacement [m] '
                        '(default: %(default)s)')
    parser.add_argument('--method', choices=('paper', 'nls'), default='nls',
                        help='nls: output fit started from the paper method, which it '
                        'falls back to if the fit fails (default); paper: analytical only')
    parser.add_argument('--align', choices=ALIGNMENTS, default='stamps',
                        help='pair samples by recorded time (default; hardware) or by '
                        'sequence (bags of a lockstep simulation)')
    parser.add_argument('--output', metavar='PARAMS.yaml', type=Path,
                        help='write the chosen parameters as a ROS 2 parameter file')
    parser.add_argument('--report', metavar='REPORT.json', type=Path,
                        help='write a JSON report of both methods and the verdict (also '
                        'for a refused model)')
    parser.add_argument('--force', action='store_true',
                        help='write the parameter file even for a refused model, but never '
                        'over an existing file (the exit status stays 1)')
    parser.add_argument('--quiet', action='store_true',
                        help='print nothing but errors')
    return parser


def _check_writable(path):
    """Refuse an output path before the work, rather than after it."""
    reason = None if path is None else unwritable_reason(path)
    if reason:
        raise _UsageError(reason)


def _params_file(args, verdict):
    """Return the parameter file to write, if any, and what was not written and why."""
    text = params_file(verdict)
    if args.output is None or verdict.accepted:
        return text, None
    if not args.force:
        return None, 'no parameter file written (--force writes a refused model)'
    if args.output.exists():
        return None, f'{args.output} exists and is not overwritten with a refused model'
    return text, f'the refused model was written to {args.output} (--force)'


def _run(args):
    for path in (args.output, args.report):
        _check_writable(path)
    if args.output is not None and args.output == args.report:
        raise _UsageError('--output and --report must be different files')

    def progress(text):
        if not args.quiet:
            print(f'{PROG}: {text}', file=sys.stderr, flush=True)

    identification = identify_bag(args.bag, args.voltage_topic, args.displacement_topic,
                                  args.method, progress, args.align)
    verdict = identification.verdict
    params_text, withheld = _params_file(args, verdict)
    contents = {}
    if args.output is not None and params_text is not None:
        contents[args.output] = params_text
    if args.report is not None:
        contents[args.report] = json.dumps(identification.to_dict(), indent=2) + '\n'
    write_files_atomically(contents)
    if not args.quiet:
        print(format_summary(identification, list(contents)))
    if not verdict.accepted:
        raise _Refused('model refused: ' + '; '.join(verdict.reasons)
                       + (f'; {withheld}' if withheld else ''))


def _say_error(error):
    # Some messages from below span lines; an error is one line.
    print(f'{PROG}: error: {" ".join(str(error).split())}', file=sys.stderr)


def main(argv=None):
    """
    Run ``hvi-identify``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.

    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        _run(args)
    except SystemExit as exit_request:
        # --help prints and exits with status 0.
        return exit_request.code
    except (_UsageError, BagError) as error:
        _say_error(error)
        return EXIT_USAGE_ERROR
    except (IdentificationError, _Refused, OSError) as error:
        _say_error(error)
        return EXIT_DATA_ERROR
    except KeyboardInterrupt:
        print(f'{PROG}: error: interrupted', file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
