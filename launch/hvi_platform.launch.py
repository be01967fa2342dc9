"""
Launch a platform of several hvi_ros legs, each in its own namespace, in real time.

The legs, their namespaces and their parameter files come from a platform
file (``platform_file``, default the package's ``config/hvi_platform.yaml``,
three legs; its format is described in
:mod:`hvi_ros.ros.platform_description`). Each
leg runs ``plant_simulator`` and ``displacement_sensor`` (the simulated
hardware, each leg its own stack and sensor), the supervised
``feedforward_compensator`` and ``hybrid_controller`` (``autostart`` false), and, without the
outer loop, a ``reference_generator``. Every node of a leg gets the
platform's common parameter file, then the leg's own (its stack and its
identified model).

The supervised nodes are brought to active by lifecycle events, leg by leg:
the compensator is configured at start and activated once configured; the
controller is configured once its compensator is active, then activated.
So a controller never runs without its feedforward. The events fire on
those transitions only: a node deactivated later (``ros2 lifecycle set
/leg_b/hybrid_controller deactivate``) stays inactive. A
``platform_supervisor`` in the platform namespace reports the legs' faults
and, with ``recover``, brings a leg back after a staleness fault
(docs/safety.md).

Launch arguments:

* ``platform_file``: the platform description;
* ``outer_loop`` (``false``): ``true`` drives the legs' setpoints from the
  example outer isolation loop (``payload_simulator`` and
  ``isolation_controller`` in the platform namespace, with the common file
  and the platform file's ``outer_loop`` parameter file) instead of one
  reference per leg;
* ``record`` (``true``): one ``bag_recorder`` for the whole platform, in
  the platform namespace, recording every leg's loop topics (and the outer
  loop's);
* ``bag`` (``''``): the recorder's output folder; empty = its default name;
* ``recover`` (``false``): the supervisor recovers legs after staleness faults.

Every node reports on the one ``/diagnostics`` topic under its fully
qualified name (``/leg_a/hybrid_controller``). The values the platform file
sets on a node (the recorder's) reach it through a temporary params file,
removed when the launch shuts down.

Example: ``ros2 launch hvi_ros hvi_platform.launch.py outer_loop:=true``.
"""

from hvi_ros.ros.launch_arguments import (
    declare_arguments, overrides_text, remove_on_shutdown, temporary_params_file,
)
from hvi_ros.ros.platform_description import load_platform
from launch import LaunchDescription
from launch.actions import EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

OUTPUT = {'output': 'screen', 'emulate_tty': True}

PLATFORM_FILE_ARGUMENT = ('platform_file', 'hvi_platform.yaml',
                          'Platform description: legs, namespaces, parameter files')
"""The launch argument of the platform file, by default the package's."""

ARGUMENTS = (
    ('outer_loop', 'false', 'Drive the legs from the example outer isolation loop',
     ('true', 'false')),
    ('record', 'true', 'Record every leg with one bag_recorder', ('true', 'false')),
    ('bag', '', 'Output folder of the recorder'),
    ('recover', 'false', 'Bring a leg back after a staleness fault', ('true', 'false')),
)
"""The further launch arguments: name, default, description and the choices, if any."""


def _change(node, transition):
    return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                       transition_id=transition))


def _when(node, start_state, goal_state, *entities):
    # Matched on the transition too, so a later deactivation does not re-activate.
    return RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, start_state=start_state, goal_state=goal_state,
        entities=list(entities)))


def _bring_up(compensator, controller):
    """Configure and activate a leg's compensator, then its controller."""
    return [
        _when(compensator, 'configuring', 'inactive',
              _change(compensator, Transition.TRANSITION_ACTIVATE)),
        _when(compensator, 'activating', 'active',
              _change(controller, Transition.TRANSITION_CONFIGURE)),
        _when(controller, 'configuring', 'inactive',
              _change(controller, Transition.TRANSITION_ACTIVATE)),
        _change(compensator, Transition.TRANSITION_CONFIGURE),
    ]


def _platform(context):
    platform = load_platform(LaunchConfiguration('platform_file').perform(context))
    outer_loop = LaunchConfiguration('outer_loop').perform(context).lower() == 'true'
    record = LaunchConfiguration('record').perform(context).lower() == 'true'
    recover = LaunchConfiguration('recover').perform(context).lower() == 'true'
    nodes, written = {}, []
    for node in platform.nodes('outer_loop' if outer_loop else 'reference',
                               LaunchConfiguration('bag').perform(context) if record else None,
                               supervise=True):
        node_class = LifecycleNode if node.managed else Node
        files = [str(path) for path in node.params_files]
        parameters = dict(node.parameters, **(
            {'recover': recover} if node.executable == 'platform_supervisor' else {}))
        if parameters:
            # A file of ours, not a parameters dict, which launch_ros would leave behind.
            key = f'{node.namespace.rstrip("/")}/{node.name}'
            written.append(temporary_params_file(overrides_text({key: parameters}),
                                                 'hvi_platform_'))
            files.append(written[-1])
        nodes[node.namespace, node.name] = node_class(
            package='hvi_ros', executable=node.executable, name=node.name,
            namespace=node.namespace, parameters=files, **OUTPUT)
    actions = ([remove_on_shutdown(written)] if written else []) + list(nodes.values())
    for leg in platform.legs:
        actions += _bring_up(nodes[leg.namespace, 'feedforward_compensator'],
                             nodes[leg.namespace, 'hybrid_controller'])
    return actions


def generate_launch_description():
    """
    Return the launch description of the platform.

    Returns
    -------
    launch.LaunchDescription
        The arguments, then the nodes of the platform file (read when the
        launch runs, so the file may be given on the command line).

    """
    return LaunchDescription(declare_arguments(PLATFORM_FILE_ARGUMENT, ARGUMENTS)
                             + [OpaqueFunction(function=_platform)])
