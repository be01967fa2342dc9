"""
Launch a platform of several hvi_ros legs, each in its own namespace, in real time.

The legs, their namespaces and their parameter files come from a platform
file (``platform_file``, default the package's ``config/hvi_platform.yaml``,
three legs; its format is described in
:mod:`hvi_ros.ros.platform_description`). Each
leg runs ``plant_simulator`` and ``displacement_sensor`` (the simulated
hardware, each leg its own stack and sensor), the managed
``feedforward_compensator`` and ``hybrid_controller``, and, without the
outer loop, a ``reference_generator``. Every node of a leg gets the
platform's common parameter file, then the leg's own (its stack and its
identified model).

The managed nodes are brought to active by lifecycle events, leg by leg:
the compensator is configured at start and activated once configured; the
controller is configured once its compensator is active, then activated.
So a controller never runs without its feedforward. The events fire on
those transitions only: a node deactivated later (``ros2 lifecycle set
/leg_b/hybrid_controller deactivate``) stays inactive.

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
* ``bag`` (``''``): the recorder's output folder; empty = its default name.

Every node reports on the one ``/diagnostics`` topic under its fully
qualified name (``/leg_a/hybrid_controller``).

Example: ``ros2 launch hvi_ros hvi_platform.launch.py outer_loop:=true``.
"""

from hvi_ros.ros.launch_arguments import declare_arguments
from hvi_ros.ros.platform_description import load_platform, NODE_NAMES, OUTER_LOOP_EXECUTABLES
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


def _leg(platform, leg, setpoints):
    files = [str(platform.params_file), str(leg.params_file)]
    actions, managed = [], {}
    for executable in platform.leg_executables(setpoints):
        name = NODE_NAMES.get(executable, executable)
        node_class = LifecycleNode if executable in NODE_NAMES else Node
        node = node_class(package='hvi_ros', executable=executable, name=name,
                          namespace=leg.namespace, parameters=files, **OUTPUT)
        managed[name] = node
        actions.append(node)
    compensator, controller = managed['feedforward_compensator'], managed['hybrid_controller']
    return actions + [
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
    setpoints = 'outer_loop' if outer_loop else 'reference'
    actions = []
    for leg in platform.legs:
        actions += _leg(platform, leg, setpoints)
    if outer_loop:
        actions += [Node(package='hvi_ros', executable=executable, name=executable,
                         namespace=platform.namespace,
                         parameters=[str(path) for path in platform.outer_loop_params_files()],
                         **OUTPUT)
                    for executable in OUTER_LOOP_EXECUTABLES]
    if LaunchConfiguration('record').perform(context).lower() == 'true':
        actions.append(Node(
            package='hvi_ros', executable='bag_recorder', name='bag_recorder',
            namespace=platform.namespace,
            parameters=[{'topics': platform.recorder_topics(setpoints),
                         'output': LaunchConfiguration('bag').perform(context)}], **OUTPUT))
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
