"""
Launch the simulated hvi_ros loop: plant, sensor, reference, feedforward, controller.

Launch arguments:

* ``params_file``: parameter file for every node; defaults to the package's
  ``config/hvi_sim.yaml`` (the built-in defaults: lockstep, the paper's test
  on the calibrated plant, inverse feedforward, hybrid control). Its keys
  are ``/**/<node>``, so they match in any namespace.
* ``namespace``: namespace of the whole graph; empty by default.
* ``one_process`` (``false``): ``true`` runs the five nodes in one process
  on one executor (the ``one_process`` executable), with the same names,
  parameters and topics.
* ``executor`` (``events``): the executor of every node process,
  ``events`` or ``single_threaded``.
* ``time_mode`` and ``sample_rate_hz`` (empty: as the parameter file
  says): set on every node by a second parameter file with the same
  ``/**/<node>`` keys, so they win, e.g. ``time_mode:=realtime
  sample_rate_hz:=1000.0`` for the loop in real time. That file is a
  temporary one, removed when the launch shuts down.
* ``steps`` (empty: as the parameter file says, 0 = no limit): samples the
  plant simulates before it stops.
* ``record`` (``false``): ``true`` also starts ``bag_recorder``, stamping
  with the simulated time (out of lockstep, without ``/clock``: with the
  publication times), and makes the plant wait for it
  (:data:`hvi_ros.ros.graph_processes.RECORDING_PLANT`: one displacement
  subscriber more; the recorder subscribes ``displacement`` last, once it
  hears every other topic), so that the bag holds every sample from the
  first (lockstep).
* ``bag`` (empty: ``hvi_bag_<date>-<time>`` in the working directory): the
  bag folder of ``record``.

In lockstep the plant simulator publishes the simulated time. Every node's
``/clock`` is remapped to the relative name ``clock``, which stays ``/clock``
without a namespace and becomes ``<namespace>/clock`` with one, so that two
graphs in one ROS domain (``namespace:=a`` and ``namespace:=b``) do not mix
their clocks. A tool that should follow the simulated time of a namespaced
graph needs the same remapping (``-r /clock:=<namespace>/clock``).

Examples: ``ros2 launch hvi_ros hvi_sim.launch.py namespace:=a one_process:=true``;
``ros2 launch hvi_ros hvi_sim.launch.py record:=true bag:=run1 steps:=20000``
(then Ctrl-C once the plant logs that it finished).
"""

from hvi_ros.ros.graph_processes import recording_parameters, RECORDING_PLANT
from hvi_ros.ros.launch_arguments import (
    declare_arguments, overrides_text, remove_on_shutdown, temporary_params_file,
)
from hvi_ros.ros.registry import LOOP_NODES
from launch import LaunchDescription
from launch.actions import OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
import yaml

_TRUE = ('true', '1', 'yes')

PARAMS_FILE_ARGUMENT = ('params_file', 'hvi_sim.yaml', 'Parameter file for every node of the loop')
"""The launch argument of the parameter file, by default the package's."""

ARGUMENTS = (
    ('namespace', '', 'Namespace of the graph; the lockstep clock moves into it'),
    ('one_process', 'false', 'true: the five nodes in one process, on one executor'),
    ('executor', 'events', 'Executor of every node process', ('events', 'single_threaded')),
    ('time_mode', '', "time_mode of every node; empty: the parameter file's",
     ('', 'lockstep', 'realtime', 'triggered')),
    ('sample_rate_hz', '', "sample_rate_hz of every node [Hz]; empty: the parameter file's"),
    ('steps', '', "Samples the plant simulates; empty: the parameter file's"),
    ('record', 'false', 'true: record the loop with bag_recorder, from the first sample'),
    ('bag', '', 'Bag folder of record; empty: hvi_bag_<date>-<time> here'),
)
"""The further launch arguments: name, default, description and the choices, if any."""


def _end_if_failed(event, context):
    """
    End the launch when the recorder failed (its bag exists, say): the plant waits for it.

    Not after a clean stop: launch would signal nodes that are ending by themselves, and
    its child watcher then reports one, reaped by the signal's poll, as died with 255.
    """
    if event.returncode:
        return [Shutdown(reason=f'bag_recorder failed with status {event.returncode}')]
    return None


def _nodes(context):
    """Return the node actions that the launch arguments ask for."""
    def value(name):
        return LaunchConfiguration(name).perform(context)

    files = [value('params_file')]
    # Launch arguments are text, read as YAML as a -p value is.
    shared = {name: yaml.safe_load(value(name)) for name in ('time_mode', 'sample_rate_hz')
              if value(name)}
    overrides = {f'/**/{name}': dict(shared) for name in LOOP_NODES}
    record = value('record').lower() in _TRUE
    if record:
        overrides['/**/plant_simulator'].update(RECORDING_PLANT)
    if value('steps'):
        overrides['/**/plant_simulator']['steps'] = int(value('steps'))
    written = []
    if any(overrides.values()):
        written.append(temporary_params_file(overrides_text(overrides), 'hvi_sim_'))
    common = {'package': 'hvi_ros', 'namespace': value('namespace'),
              'parameters': files + written, 'remappings': [('/clock', 'clock')],
              'output': 'screen', 'emulate_tty': True}
    executor = ['--executor', value('executor')]
    recorder = []
    if record:
        # A file of ours, not a parameters dict, which launch_ros would leave behind.
        written.append(temporary_params_file(overrides_text(
            {'/**/bag_recorder': recording_parameters(value('bag'))}), 'hvi_sim_recorder_'))
        recorder = [Node(executable='bag_recorder', name='bag_recorder',
                         on_exit=_end_if_failed, **{**common, 'parameters': written[-1:]})]
    cleanup = [remove_on_shutdown(written)] if written else []
    if value('one_process').lower() in _TRUE:
        # No name: a node name given to launch would rename every node of the process.
        return cleanup + [Node(executable='one_process',
                               arguments=['--nodes', ','.join(LOOP_NODES), *executor],
                               **common)] + recorder
    return cleanup + [Node(executable=name, name=name, arguments=executor, **common)
                      for name in LOOP_NODES] + recorder


def generate_launch_description():
    """
    Return the launch description of the simulated loop.

    Returns
    -------
    launch.LaunchDescription
        The arguments and the nodes, one process each or all in one.

    """
    return LaunchDescription(declare_arguments(PARAMS_FILE_ARGUMENT, ARGUMENTS)
                             + [OpaqueFunction(function=_nodes)])
