"""
The node reference, ``docs/nodes.md``, written from the nodes' declarations.

``python -m hvi_ros.ros.node_reference > docs/nodes.md`` regenerates it; a test fails when
the committed file differs, and another checks it against running nodes.
"""

import sys

from hvi_ros.ros.graph_processes import format_value
from hvi_ros.ros.qos import publisher_qos, subscription_qos
from hvi_ros.ros.qos_events import describe_qos
from hvi_ros.ros.registry import declarations, NODE_EXECUTABLES, node_module, stage_class
from hvi_ros.ros.stage import LIFECYCLE_INTERFACES
from hvi_ros.ros.usage import default_text, module_summary

__all__ = ['format_reference', 'loop_qos', 'main', 'parameter_range', 'stage_reference']

_HEADER = """\
# Node reference

Generated from the nodes' declarations by `python -m hvi_ros.ros.node_reference`; a test
fails when this file is stale. SI units (REP 103). Every loop node is a lifecycle node with
`autostart` (true: it configures and activates itself), so `ros2 run` starts it at once and a
supervisor starts it with `-p autostart:=false`.

```bash
ros2 run hvi_ros hybrid_controller --help
ros2 run hvi_ros hybrid_controller --ros-args -p autostart:=false
ros2 lifecycle set /hybrid_controller configure
ros2 lifecycle set /hybrid_controller activate
```

Every loop node also serves the lifecycle interfaces:

| interface | type | what |
| --- | --- | --- |
"""


def parameter_range(spec):
    """
    Return a parameter's accepted values in a few characters.

    Parameters
    ----------
    spec : hvi_ros.ros.parameters.ParamSpec
        The parameter.

    Returns
    -------
    str
        Its choices, its inclusive range (``[low, high]``), or ``''``.

    """
    if spec.choices:
        return ', '.join(spec.choices)
    if spec.low is None and spec.high is None:
        return ''
    low = '-inf' if spec.low is None else format_value(spec.low)
    high = 'inf' if spec.high is None else format_value(spec.high)
    return f'[{low}, {high}]'


def loop_qos(stage, direction, topic):
    """
    Return the QoS of a stage's topic in real time and in lockstep.

    Parameters
    ----------
    stage : type
        A :class:`~hvi_ros.ros.stage.Stage` subclass.
    direction : str
        ``'publishes'`` or ``'subscribes'``.
    topic : str
        One of its inputs or outputs.

    Returns
    -------
    str
        ``'real time: ...; lockstep: ...'`` from :mod:`hvi_ros.ros.qos`, or the input's own
        profile; ``''`` for a topic that is neither.

    """
    if direction == 'publishes' and any(out.topic == topic for out in stage.outputs):
        profile = publisher_qos
    elif direction == 'subscribes':
        (spec,) = [spec for spec in stage.inputs if spec.topic == topic] or (None,)
        if spec is None:
            return ''
        if spec.qos is not None:
            return describe_qos(spec.qos)
        profile = subscription_qos
    else:
        return ''
    return (f'real time: {describe_qos(profile("realtime"))}; '
            f'lockstep: {describe_qos(profile("lockstep"))}')


def _cell(text):
    return ' '.join(str(text).split()).replace('|', '\\|')


def stage_reference(stage):
    """
    Return the reference section of a stage, from its class's declarations alone.

    Parameters
    ----------
    stage : type
        A :class:`~hvi_ros.ros.stage.Stage` subclass.

    Returns
    -------
    list of str
        Markdown lines: its name, module summary, parameter table and topic table.

    """
    return _section(stage.name, sys.modules[stage.__module__].__doc__, stage.all_params(),
                    stage.interfaces(), stage)


def _node_section(name):
    stage = stage_class(name)
    if stage is not None:
        return stage_reference(stage)
    return _section(name, node_module(name).__doc__, *declarations(name), None)


def _section(name, docstring, parameters, interfaces, stage):
    summary = module_summary(docstring or name)
    lines = ['', f'## {name}', '', summary, '']
    if parameters:
        lines += ['| parameter | type | default | unit | range | read-only | description |',
                  '| --- | --- | --- | --- | --- | --- | --- |']
        for spec in parameters:
            lines.append('| ' + ' | '.join(_cell(cell) for cell in (
                f'`{spec.name}`', spec.kind, default_text(spec, parameters, '`'), spec.unit,
                parameter_range(spec), 'yes' if spec.read_only else '', spec.description)) + ' |')
        lines.append('')
    rows = [topic for topic in interfaces if topic not in LIFECYCLE_INTERFACES]
    if rows:
        lines += ['| direction | name | type | QoS | what |', '| --- | --- | --- | --- | --- |']
        for topic in rows:
            qos = loop_qos(stage, topic.direction, topic.name) if stage else ''

            lines.append('| ' + ' | '.join(_cell(cell) for cell in (
                topic.direction, f'`{topic.name}`', topic.interface, qos,
                topic.description)) + ' |')
    return lines


def format_reference():
    """
    Return the text of ``docs/nodes.md``.

    Returns
    -------
    str
        Markdown: the lifecycle interfaces, then every executable's parameters and topics.

    """
    lines = _HEADER.splitlines()
    for topic in LIFECYCLE_INTERFACES:
        lines.append(f'| `{topic.name}` | {topic.interface} | {_cell(topic.description)} |')
    for name in NODE_EXECUTABLES:
        lines += _node_section(name)
    return '\n'.join(lines) + '\n'


def main():
    """
    Print the node reference.

    Returns
    -------
    int
        Exit code 0.

    """
    sys.stdout.write(format_reference())
    return 0


if __name__ == '__main__':
    sys.exit(main())
