"""
A platform of several legs: its description file and the nodes it runs.

The launch file ``hvi_platform.launch.py`` and :func:`start_platform`
(tests, ``hvi-isolation``) start the same :meth:`Platform.nodes`; the file
format is in docs/ros.md. Nothing here imports rclpy.
"""

from dataclasses import dataclass
from pathlib import Path

from hvi_ros.core.choices import require_choice
from hvi_ros.ros.graph_processes import NodeProcess
import yaml

__all__ = [
    'LEG_EXECUTABLES', 'LEG_TOPICS', 'Leg', 'MANAGED_NODES',
    'OUTER_LOOP_EXECUTABLES', 'OUTER_LOOP_TOPICS', 'Platform', 'PlatformNode',
    'SETPOINT_SOURCES', 'load_platform', 'start_platform',
]

SETPOINT_SOURCES = ('reference', 'outer_loop')
"""Where the legs' setpoints come from: a reference generator per leg, or the outer loop."""

LEG_EXECUTABLES = ('plant_simulator', 'displacement_sensor', 'feedforward_compensator',
                   'hybrid_controller')
"""Executables of every leg, in start order; plus ``reference_generator`` for ``reference``."""

MANAGED_NODES = ('feedforward_compensator', 'hybrid_controller')
"""Nodes of a leg that its supervisor brings up, compensator first: it feeds the controller."""

OUTER_LOOP_EXECUTABLES = ('payload_simulator', 'isolation_controller')
"""Executables of the outer loop, in the platform namespace."""

LEG_TOPICS = ('displacement_setpoint', 'feedforward_voltage', 'drive_voltage', 'displacement',
              'measured_displacement')
"""Float64 topics of a leg that the platform recorder records."""

OUTER_LOOP_TOPICS = ('floor_displacement', 'payload_displacement')
"""Float64 topics of the outer loop that the platform recorder records."""


def _absolute_namespace(value, what):
    if not isinstance(value, str) or not value.startswith('/') or value == '/' or (
            not value[1:].replace('/', '').replace('_', '').isalnum()):
        raise ValueError(f'{what} must be an absolute namespace such as /leg_a, got {value!r}')
    return value.rstrip('/')


def _params_file(folder, value, what):
    if not isinstance(value, str) or not value:
        raise ValueError(f'{what} must name a parameter file, got {value!r}')
    path = (folder / value).resolve()
    if not path.is_file():
        raise ValueError(f'{what} {value!r}: no such file {path}')
    return path


@dataclass(frozen=True)
class Leg:
    """A leg: its ``name``, the absolute ``namespace`` of its chain and its ``params_file``."""

    name: str
    namespace: str
    params_file: Path

    def resolve(self, name):
        """Return the relative node or topic ``name`` in the leg's namespace."""
        return f'{self.namespace}/{name}'


@dataclass(frozen=True)
class PlatformNode:
    """
    One node that a platform runs.

    Its ``executable`` and node ``name``, its absolute ``namespace``, its
    ``params_files`` in the order they apply and its ``parameters`` after them.
    """

    executable: str
    name: str
    namespace: str
    params_files: tuple
    parameters: dict

    @property
    def managed(self):
        """Whether the node waits for its supervisor to bring it up (``autostart`` false)."""
        return self.name in MANAGED_NODES


@dataclass(frozen=True)
class Platform:
    """
    A platform description, as :func:`load_platform` reads it.

    ``namespace`` holds the outer loop and the recorder, ``params_file`` goes to
    every node first, ``legs`` are :class:`Leg`, and ``outer_loop_params_file``
    follows ``params_file`` for the outer loop.
    """

    namespace: str
    params_file: Path
    legs: tuple
    outer_loop_params_file: Path = None

    def outer_loop_params_files(self):
        """Return the parameter files of the outer loop's nodes, in order."""
        return (self.params_file,) + ((self.outer_loop_params_file,)
                                      if self.outer_loop_params_file else ())

    def managed_nodes(self):
        """Return the fully qualified names of the managed nodes, in bring-up order."""
        return [leg.resolve(name) for leg in self.legs for name in MANAGED_NODES]

    def recorder_topics(self, setpoints):
        """Return the absolute topics to record; ``setpoints`` ``outer_loop`` adds its own."""
        topics = [leg.resolve(name) for leg in self.legs for name in LEG_TOPICS]
        if setpoints == 'outer_loop':
            topics += [f'{self.namespace}/{name}' for name in OUTER_LOOP_TOPICS]
        return topics

    def leg_executables(self, setpoints):
        """Return the executables of one leg for ``setpoints``, one of :data:`SETPOINT_SOURCES`."""
        require_choice('setpoints', setpoints, SETPOINT_SOURCES)
        return LEG_EXECUTABLES + (('reference_generator',) if setpoints == 'reference' else ())

    def nodes(self, setpoints, record=None, supervise=False):
        """
        Return every :class:`PlatformNode` of the platform, in start order.

        The legs' nodes come first (the common file, then the leg's), then the outer
        loop's for ``setpoints`` ``outer_loop``, then, unless ``record`` is None, a
        ``bag_recorder`` writing to ``record`` (``''``: its default name), then with
        ``supervise`` the ``platform_supervisor`` of the legs.
        """
        groups = [(leg.namespace, (self.params_file, leg.params_file),
                   self.leg_executables(setpoints)) for leg in self.legs]
        if setpoints == 'outer_loop':
            groups.append((self.namespace, self.outer_loop_params_files(),
                           OUTER_LOOP_EXECUTABLES))
        nodes = [PlatformNode(executable, executable, namespace, files,
                              {'autostart': False} if executable in MANAGED_NODES else {})
                 for namespace, files, executables in groups for executable in executables]
        if record is not None:
            nodes.append(PlatformNode('bag_recorder', 'bag_recorder', self.namespace, (), {
                'topics': self.recorder_topics(setpoints), 'output': str(record)}))
        if supervise:
            nodes.append(PlatformNode('platform_supervisor', 'platform_supervisor',
                                      self.namespace, (self.params_file,),
                                      {'legs': [leg.namespace for leg in self.legs]}))
        return tuple(nodes)


def load_platform(path):
    """
    Read the platform description at ``path``; its paths are relative to it.

    Raises ``ValueError`` with the reason if the file is not a valid description.
    """
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f'cannot read the platform file {path}: {error}') from None
    description = document.get('platform') if isinstance(document, dict) else None
    if not isinstance(description, dict):
        raise ValueError(f'{path}: the top-level key must be platform')
    folder = path.resolve().parent
    namespace = _absolute_namespace(description.get('namespace'), 'platform.namespace')
    common = _params_file(folder, description.get('params_file'), 'platform.params_file')
    entries = description.get('legs')
    if not isinstance(entries, list) or not entries:
        raise ValueError(f'{path}: platform.legs must list at least one leg')
    legs = []
    for index, entry in enumerate(entries):
        where = f'platform.legs[{index}]'
        if not isinstance(entry, dict) or not isinstance(entry.get('name'), str):
            raise ValueError(f'{where} needs a name, a namespace and a params_file')
        legs.append(Leg(entry['name'], _absolute_namespace(entry.get('namespace'),
                                                           f'{where}.namespace'),
                        _params_file(folder, entry.get('params_file'), f'{where}.params_file')))
    spaces = [namespace] + [leg.namespace for leg in legs]
    names = [leg.name for leg in legs]
    if len(set(spaces)) != len(spaces) or len(set(names)) != len(names):
        raise ValueError(f'{path}: leg names and namespaces must be unique and differ from '
                         'the platform namespace')
    outer_loop = description.get('outer_loop')
    if outer_loop is not None and not isinstance(outer_loop, dict):
        raise ValueError(f'{path}: platform.outer_loop must hold a params_file')
    outer_file = (None if outer_loop is None else
                  _params_file(folder, outer_loop.get('params_file'),
                               'platform.outer_loop.params_file'))
    return Platform(namespace, common, tuple(legs), outer_file)


def start_platform(platform, env, setpoints='reference', parameters=None, record=None,
                   supervise=False):
    """
    Start every node of a platform, one process each; the supervised ones unconfigured.

    Parameters
    ----------
    platform : Platform
        The description.
    env : mapping
        Environment of the processes (:func:`~hvi_ros.ros.graph_processes.ros_environment`).
    setpoints : str, optional
        One of :data:`SETPOINT_SOURCES`.
    parameters : mapping, optional
        Extra parameter values by executable, applied after the files.
    record : str, optional
        Bag that one ``bag_recorder`` records into; None records nothing.
    supervise : bool, optional
        Start the legs' ``platform_supervisor`` too.

    Returns
    -------
    dict
        :class:`~hvi_ros.ros.graph_processes.NodeProcess` by ``(namespace, executable)``.

    """
    parameters = parameters or {}
    return {(node.namespace, node.executable): NodeProcess(
        node.executable, env, namespace=node.namespace, params_files=node.params_files,
        parameters={**node.parameters, **parameters.get(node.executable, {})} or None)
        for node in platform.nodes(setpoints, record, supervise)}
