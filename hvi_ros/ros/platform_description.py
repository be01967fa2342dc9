"""
A platform of several legs: its description file and the nodes it runs.

An isolation platform has several piezo legs, each with its own identified
model. ``config/hvi_platform.yaml`` describes one::

    platform:
      namespace: /platform              # the outer loop and the recorder
      params_file: platform/common.yaml # given to every node first
      legs:
        - name: leg_a
          namespace: /leg_a
          params_file: platform/leg_a.yaml  # that leg's plant and model
        - ...
      outer_loop:                       # optional
        params_file: platform/outer_loop.yaml

Paths are relative to the description file. Each leg runs its chain in its
own namespace (:data:`LEG_EXECUTABLES`): the simulated hardware
(``plant_simulator``, ``displacement_sensor``), the supervised (``autostart`` false)
``feedforward_compensator`` and ``hybrid_controller``, and, when the
setpoints come from the legs themselves, a ``reference_generator``. Every
leg node gets the common file, then its leg's file (rcl applies the later
file's entries last). The platform's own namespace holds the outer loop
(``payload_simulator`` and ``isolation_controller``, see
:mod:`hvi_ros.core.isolation`), which gets the common file then its own,
and one ``bag_recorder`` for all legs;
``/diagnostics`` is absolute, so all nodes report on one stream, each under
its fully qualified name (``/leg_a/hybrid_controller``).

``launch/hvi_platform.launch.py`` and :func:`start_platform` (tests and
``hvi-isolation``, without ``ros2 launch``) start the same nodes, those of
:meth:`Platform.nodes`. Nothing here imports rclpy.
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
"""Nodes of a leg that its supervisor brings up (``autostart`` false), in bring-up order: the
compensator feeds the controller."""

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
    """
    A leg of the platform: where its chain runs and with which parameters.

    Parameters
    ----------
    name : str
        Its name, e.g. ``'leg_a'``.
    namespace : str
        Absolute namespace of its chain, e.g. ``'/leg_a'``.
    params_file : pathlib.Path
        Its parameter file: its plant (the truth) and its identified model.

    """

    name: str
    namespace: str
    params_file: Path

    def resolve(self, name):
        """
        Return a node or topic name in the leg's namespace.

        Parameters
        ----------
        name : str
            Relative name: ``'hybrid_controller'``, ``'drive_voltage'``, ...

        Returns
        -------
        str
            Absolute: ``'/leg_a/hybrid_controller'``, ``'/leg_a/drive_voltage'``, ...

        """
        return f'{self.namespace}/{name}'


@dataclass(frozen=True)
class PlatformNode:
    """
    One node that a platform runs, as the launch file and :func:`start_platform` start it.

    Parameters
    ----------
    executable : str
        Its executable in the package.
    name : str
        Its node name.
    namespace : str
        Its absolute namespace.
    params_files : tuple of pathlib.Path
        Its parameter files, in the order they apply.
    parameters : dict
        Parameter values after the files, by name.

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

    Parameters
    ----------
    namespace : str
        Namespace of the outer loop and the recorder.
    params_file : pathlib.Path
        Parameter file given to every node first.
    legs : tuple of Leg
        The legs, in order.
    outer_loop_params_file : pathlib.Path, optional
        Parameter file of the outer loop, after ``params_file``.

    """

    namespace: str
    params_file: Path
    legs: tuple
    outer_loop_params_file: Path = None

    def outer_loop_params_files(self):
        """
        Return the parameter files of the outer loop's nodes, in order.

        Returns
        -------
        tuple of pathlib.Path
            The common file, then the outer loop's own if there is one.

        """
        return (self.params_file,) + ((self.outer_loop_params_file,)
                                      if self.outer_loop_params_file else ())

    def managed_nodes(self):
        """
        Return the managed nodes in bring-up order.

        Returns
        -------
        list of str
            Fully qualified names: every leg's compensator and controller,
            leg by leg.

        """
        return [leg.resolve(name) for leg in self.legs for name in MANAGED_NODES]

    def recorder_topics(self, setpoints):
        """
        Return the topics the platform recorder records.

        Parameters
        ----------
        setpoints : str
            One of :data:`SETPOINT_SOURCES`; the outer loop adds its topics.

        Returns
        -------
        list of str
            Absolute topic names: every leg's :data:`LEG_TOPICS`, then the
            outer loop's.

        """
        topics = [leg.resolve(name) for leg in self.legs for name in LEG_TOPICS]
        if setpoints == 'outer_loop':
            topics += [f'{self.namespace}/{name}' for name in OUTER_LOOP_TOPICS]
        return topics

    def leg_executables(self, setpoints):
        """
        Return the executables of one leg.

        Parameters
        ----------
        setpoints : str
            One of :data:`SETPOINT_SOURCES`.

        Returns
        -------
        tuple of str
            :data:`LEG_EXECUTABLES`, with ``reference_generator`` for
            ``reference``.

        Raises
        ------
        ValueError
            If ``setpoints`` is unknown.

        """
        require_choice('setpoints', setpoints, SETPOINT_SOURCES)
        return LEG_EXECUTABLES + (('reference_generator',) if setpoints == 'reference' else ())

    def nodes(self, setpoints, record=None):
        """
        Return every node of the platform, in start order.

        Parameters
        ----------
        setpoints : str
            One of :data:`SETPOINT_SOURCES`; ``outer_loop`` adds
            :data:`OUTER_LOOP_EXECUTABLES` in the platform namespace, after
            the legs.
        record : str, optional
            Output folder of one ``bag_recorder`` in the platform namespace,
            last, that records :meth:`recorder_topics` (``''``: its default
            name); None records nothing.

        Returns
        -------
        tuple of PlatformNode
            Leg by leg, each leg's :meth:`leg_executables` with the common
            file then the leg's; then the outer loop's, then the recorder.

        Raises
        ------
        ValueError
            If ``setpoints`` is unknown.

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
        return tuple(nodes)


def load_platform(path):
    """
    Read a platform description.

    Parameters
    ----------
    path : str or pathlib.Path
        The YAML file.

    Returns
    -------
    Platform
        With absolute parameter file paths.

    Raises
    ------
    ValueError
        If the file is not a valid description, with the reason: missing
        keys, namespaces that are not absolute or not unique, parameter
        files that do not exist.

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


def start_platform(platform, env, setpoints='reference', parameters=None, record=None):
    """
    Start every node of a platform, one process each, without ``ros2 launch``.

    The supervised nodes start unconfigured: bring them up with
    :func:`hvi_ros.ros.lifecycle_client.bring_up` on
    :meth:`Platform.managed_nodes`.

    Parameters
    ----------
    platform : Platform
        The description.
    env : mapping
        Environment of the processes, see
        :func:`hvi_ros.ros.graph_processes.ros_environment`.
    setpoints : str, optional
        One of :data:`SETPOINT_SOURCES`; ``outer_loop`` starts
        :data:`OUTER_LOOP_EXECUTABLES` in the platform namespace.
    parameters : mapping, optional
        Extra parameter values by executable, each a mapping by name,
        applied after the files (e.g. a shorter ``diagnostics_period_s``).
    record : str, optional
        Bag to record every leg (and the outer loop) into, with one
        ``bag_recorder`` in the platform namespace; None records nothing.

    Returns
    -------
    dict
        :class:`~hvi_ros.ros.graph_processes.NodeProcess` by
        ``(namespace, executable)``.

    """
    parameters = parameters or {}
    return {(node.namespace, node.executable): NodeProcess(
        node.executable, env, namespace=node.namespace, params_files=node.params_files,
        parameters={**node.parameters, **parameters.get(node.executable, {})} or None)
        for node in platform.nodes(setpoints, record)}
