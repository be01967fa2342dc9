"""
The ``--help`` text of the node executables: usage, parameters and topics.

Every node module lists its parameters (:class:`~hvi_ros.ros.parameters.ParamSpec`)
and its topics and services (:class:`TopicSpec`); :func:`format_usage` turns
the two tables and the module's docstring into the text that ``ros2 run
hvi_ros <node> --help`` prints, so the help cannot drift from what the node
declares.

The Float64 topics that link the nodes are described once, in
:data:`LOOP_TOPICS`; a node lists one with :func:`loop_topic`, adding what
is particular to its end. The options of an executable before
``--ros-args`` (:data:`hvi_ros.ros.executors.EXECUTOR_USAGE` where
``--executor`` is accepted) appear in the usage line and under
``options``; a section with nothing in it is left out.
"""

from dataclasses import dataclass
import textwrap

from hvi_ros.ros.graph_processes import format_value

__all__ = [
    'DIRECTIONS', 'FLOAT64', 'LOOP_TOPICS', 'TopicSpec', 'format_usage', 'loop_topic',
    'module_summary',
]

DIRECTIONS = ('subscribes', 'publishes', 'serves', 'calls')
"""What a node does with a topic (the first two) or a service (the last two)."""

FLOAT64 = 'std_msgs/msg/Float64'
"""The message type of every loop topic."""

LOOP_TOPICS = {
    'displacement_setpoint': ('Desired displacement of the stack', 'm'),
    'displacement_setpoint_preview': ('The setpoint at the preview horizon ahead', 'm'),
    'feedforward_voltage': ('Voltage that makes the identified model follow the setpoint', 'V'),
    'drive_voltage': ('Drive voltage of the amplifier', 'V'),
    'displacement': ('True displacement of the stack', 'm'),
    'measured_displacement': ('Sensor reading of the displacement', 'm'),
    'disturbance': ('Displacement added to the output of the stack', 'm'),
    'floor_displacement': ('Base sensor: the displacement of the floor', 'm'),
    'payload_displacement': ('Payload sensor: the displacement of the payload', 'm'),
}
"""The Float64 topics between the nodes: what each carries, and its unit."""

_WIDTH = 79
_INDENT = ' ' * 6


@dataclass(frozen=True)
class TopicSpec:
    """
    One topic or service of a node.

    Parameters
    ----------
    direction : str
        One of :data:`DIRECTIONS`.
    name : str
        Name as the node uses it (relative names take the namespace).
    interface : str
        Message or service type, e.g. :data:`FLOAT64`.
    description : str
        What it carries, with the unit in brackets, and when it exists.

    """

    direction: str
    name: str
    interface: str
    description: str


def loop_topic(direction, name, note=''):
    """
    Return the spec of a loop topic as one node uses it.

    Parameters
    ----------
    direction : str
        ``'subscribes'`` or ``'publishes'``.
    name : str
        A key of :data:`LOOP_TOPICS`, or ``'<prefix>/'`` and a key for one
        topic in each of several namespaces, e.g. ``'<leg>/displacement'``.
    note : str, optional
        What is particular to this end: when it exists, what the node does
        with it.

    Returns
    -------
    TopicSpec
        The Float64 topic, described as :data:`LOOP_TOPICS` has it, then the note.

    """
    meaning, unit = LOOP_TOPICS[name.rpartition('/')[2]]
    return TopicSpec(direction, name, FLOAT64, '; '.join(filter(None, (meaning, note)))
                     + f' [{unit}]')


def module_summary(docstring):
    """
    Return the first paragraph of a module docstring as one line.

    Parameters
    ----------
    docstring : str
        The docstring.

    Returns
    -------
    str
        Its summary.

    """
    return ' '.join(docstring.strip().split('\n\n')[0].split())


def _wrapped(text, indent=_INDENT):
    return textwrap.wrap(text, _WIDTH, initial_indent=indent, subsequent_indent=indent,
                         break_on_hyphens=False)


def default_text(spec, specs, quote=''):
    """Return a spec's default as text; a derived one's in lockstep and in real time."""
    if not spec.derive:
        return quote + (format_value(spec.default) if spec.default != '' else "''") + quote
    from hvi_ros.ros.parameters import derived_defaults  # parameters imports this module
    modes = next(other.choices for other in specs if other.name == 'time_mode')
    shown = {'lockstep' if mode == 'lockstep' else 'real time':
             derived_defaults(specs, mode)[spec.name] for mode in modes}
    return ', '.join(f'{quote}{format_value(value)}{quote} {label}'
                     for label, value in shown.items())


def _parameter_lines(spec, specs):
    notes = [' '.join(spec.description.split())]
    if spec.read_only:
        notes.append('read-only')
    if spec.choices:
        notes.append('one of ' + ', '.join(spec.choices))
    return ([f'  {spec.name} ({spec.kind}, {spec.unit}) = {default_text(spec, specs)}']
            + _wrapped('; '.join(notes)))


def format_usage(executable, docstring, parameters, topics, notes=(), options=()):
    """
    Return the help text of a node executable.

    Parameters
    ----------
    executable : str
        Its name, e.g. ``'hybrid_controller'``.
    docstring : str
        Its module's docstring, whose first paragraph says what it does.
    parameters : sequence of ParamSpec
        Its parameters.
    topics : sequence of TopicSpec
        Its topics and services.
    notes : sequence of str, optional
        Further paragraphs, e.g. about parameters declared outside the table.
    options : sequence of tuple, optional
        ``(synopsis, description)`` of each option before ``--ros-args``,
        e.g. :data:`hvi_ros.ros.executors.EXECUTOR_USAGE`.

    Returns
    -------
    str
        The text, ending with a newline; a section with nothing to list
        (parameters, topics and services) is left out.

    """
    synopsis = ''.join(f' [{option}]' for option, _ in options)
    lines = [
        f'usage: ros2 run hvi_ros {executable} [-h]{synopsis} [--ros-args [-p NAME:=VALUE] '
        '[--params-file FILE] [-r FROM:=TO] ...]',
        '',
        *textwrap.wrap(module_summary(docstring), _WIDTH),
        '',
        '-h, --help: print this text and exit. ROS arguments come after --ros-args;',
        'a -p after a --params-file of the package overrides the file.',
    ]
    if options:
        lines += ['', 'options (before --ros-args):']
        for option, description in options:
            lines += [f'  {option}'] + _wrapped(' '.join(description.split()))
    if parameters:
        lines += ['', 'parameters (name (type, unit) = default; description):']
        for spec in parameters:
            lines += _parameter_lines(spec, parameters)
    if topics:
        lines += ['', 'topics and services:']
    for topic in topics:
        lines.append(f'  {topic.direction} {topic.name} ({topic.interface})')
        lines += _wrapped(' '.join(topic.description.split()))
    for note in notes:
        lines += [''] + textwrap.wrap(' '.join(note.split()), _WIDTH)
    return '\n'.join(lines) + '\n'
