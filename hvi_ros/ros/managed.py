"""
Managed (lifecycle) operation of the nodes that drive the stack.

``managed_hybrid_controller`` and ``managed_feedforward_compensator`` run
the hybrid controller and the feedforward compensator as ROS 2 managed
nodes (``rclpy.lifecycle``, ``lifecycle_msgs``), under the same node names,
with the same topics and parameters and, while active, the same behaviour
as the unmanaged nodes in real time. A supervisor drives them through the
standard lifecycle services (``~/change_state``, ``~/get_state``, ...;
``ros2 lifecycle set <node> configure``); every transition is published on
``~/transition_event``. The output is published with a lifecycle
publisher, so no drive leaves the node outside the active state.

* **unconfigured** (after start, after cleanup, after an error): the
  parameters are declared but not checked; a change is checked against its
  own range and choices only. ``/diagnostics`` reports the state.
* **configure** checks every parameter together and builds the core
  objects, as the unmanaged node does at start; a refusal is logged with
  its reason and the node stays unconfigured. It creates the topics. The
  held drive is ``initial_voltage`` until the node has driven.
* **inactive**: inputs are received (latest values), nothing is computed
  and nothing published.
* **activate** starts from the held drive without a jump: the controller's
  first drive is the held voltage (in ``pi`` and ``hybrid`` the integral is
  set so that ``v_ff + p e + I`` equals it), then the law and the slew
  limit take over; the compensator's model is at rest at the held voltage,
  and its output moves from there at ``max_slew_rate`` until it meets the
  inverse of the setpoint.
* **deactivate** ramps the output from its last value to ``rest_voltage``
  at ``max_slew_rate``, one sample per period of ``sample_rate_hz`` (one
  sample if ``max_slew_rate`` is 0), answers the service once its
  subscribers have acknowledged the last sample (1 s at most), then stops
  publishing. ``rest_voltage`` is then the held drive.
* **error processing** (a transition that fails with an error, or a fault
  while active: an input that was there lost or rejected for longer than
  ``fault_timeout_s``, after which the node deactivates itself with an
  error): the same ramp if the output was live, then the topics and core
  objects go and the node is unconfigured, ready to be configured again.
* **cleanup** removes the topics and core objects; **shutdown** ramps
  first if active.

The managed nodes run in real time only (``time_mode`` ``realtime``): a
lockstep loop needs every node publishing one sample per sample, which a
supervisor cannot stop and start. The ramp is paced by the node itself and
holds its executor for its duration (at most ``(v_max - v_min) /
max_slew_rate``); the node answers nothing else meanwhile, so a ramp cannot
be interleaved with loop samples. Ctrl-C or SIGTERM end the process at
once, with no ramp (the amplifier holds the last drive): deactivate first.
"""

import time

from hvi_ros.core.bumpless import ramp
from hvi_ros.ros.health import ERROR, HealthReporter, OK
from hvi_ros.ros.parameters import (
    INITIAL_VOLTAGE, ParameterError, ParamSpec, REALTIME_ONLY, with_check,
    within_voltage_limits,
)
from hvi_ros.ros.usage import TopicSpec
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNodeMixin, TransitionCallbackReturn

__all__ = ['DEFAULT_FAULT_TIMEOUT_S', 'LIFECYCLE_INTERFACES', 'ManagedDrive', 'check_rest_voltage',
           'managed_parameters',
           'publish_paced']

LIFECYCLE_INTERFACES = (
    TopicSpec('serves', '~/change_state', 'lifecycle_msgs/srv/ChangeState',
              'Run a transition: configure, activate, deactivate, cleanup, shutdown [-]'),
    TopicSpec('serves', '~/get_state', 'lifecycle_msgs/srv/GetState', 'The current state [-]'),
    TopicSpec('serves', '~/get_available_states, ~/get_available_transitions, '
              '~/get_transition_graph', 'lifecycle_msgs/srv', 'The state machine [-]'),
    TopicSpec('publishes', '~/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
              'Every transition [-]'),
)
"""The lifecycle services and topic of a managed node, as the help texts list them."""

DEFAULT_FAULT_TIMEOUT_S = 0.5
"""Default time an input may stay lost or rejected while active [s]."""

_ACK_TIMEOUT = Duration(seconds=1.0)


def managed_parameters(specs, extra=()):
    """
    Return the parameter specs of a managed node.

    Parameters
    ----------
    specs : sequence of ParamSpec
        The unmanaged node's specs.
    extra : sequence of ParamSpec, optional
        Specs the managed node adds, besides ``rest_voltage`` and
        ``fault_timeout_s``.

    Returns
    -------
    tuple of ParamSpec
        ``specs`` with ``time_mode`` limited to ``realtime``, then
        ``rest_voltage``, ``fault_timeout_s`` and ``extra``.

    """
    return tuple(REALTIME_ONLY if spec.name == 'time_mode' else spec for spec in specs) + (
        ParamSpec('rest_voltage', float(INITIAL_VOLTAGE),
                  'Voltage the output ramps to on deactivation and on an error, and holds '
                  'while inactive; from v_min to v_max [V]'),
        ParamSpec('fault_timeout_s', DEFAULT_FAULT_TIMEOUT_S,
                  'Active: time an input may stay lost or rejected before the node parks its '
                  'output and goes through error processing; 0 = never [s]', low=0.0),
        *extra)


check_rest_voltage = within_voltage_limits('rest_voltage')
"""Check that ``rest_voltage`` lies within ``[v_min, v_max]``."""


def publish_paced(publish, values, period):
    """
    Publish values one per period, the first at once.

    Parameters
    ----------
    publish : callable
        ``publish(value)``.
    values : sequence of float
        What to publish, in order.
    period : float
        Time between two values [s]; the deadlines are absolute (steady
        clock), so a late sample does not delay the next ones.

    """
    start = time.monotonic()
    for index, value in enumerate(values):
        delay = start + index * period - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        publish(value)


class ManagedDrive(LifecycleNodeMixin):
    """
    Lifecycle transitions of a node whose output drives the stack.

    A managed node derives from this class first and from the unmanaged
    node class (a :class:`~hvi_ros.ros.parameter_node.ParameterNode`) second; its
    constructor runs the node class's constructor, which declares the
    class's ``MANAGED_PARAMETERS`` with ``deferred=True`` (the start of the
    node class is replaced by one that only creates :attr:`health`), then
    sets up the state machine, unconfigured. The node class provides
    ``_node_parameters``, ``_set_up(create_publisher)``, ``_publisher``,
    ``_publish(voltage)`` and ``_health()``; the managed node adds:

    * ``_output_voltage``: the last output [V];
    * ``_start_loop()`` and ``_stop_loop()``: start and stop computing
      (idempotent);
    * ``_park(voltage)``: put the core at rest at a voltage after the ramp;
    * ``_tear_down()``: remove the topics and timers of ``_set_up``.

    Each transition callback ``on_<transition>(state)`` takes the
    ``rclpy.lifecycle.LifecycleState`` before the transition and returns
    ``rclpy.lifecycle.TransitionCallbackReturn.SUCCESS`` unless its
    docstring says otherwise.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``parameter_overrides``, ...).

    Raises
    ------
    hvi_ros.ros.parameters.ParameterError
        If a parameter cannot be declared, or ``diagnostics_period_s`` is
        refused (the diagnostics run in every state).

    """

    def __init__(self, **kwargs):
        # The node class first: the state machine needs the node.
        super(LifecycleNodeMixin, self).__init__(**kwargs)
        LifecycleNodeMixin.__init__(self)
        self._lifecycle_state = 'unconfigured'
        self._fault = None
        self._held = None

    def _declare_parameters(self, specs, build, check_start, deferred=False):
        # The managed table instead, deferred: configure checks it.
        return super()._declare_parameters(
            self.MANAGED_PARAMETERS, with_check(build, check_rest_voltage), check_start,
            deferred=True)

    def _start(self):
        # Unconfigured: only the health reports run, in every state.
        self.health = HealthReporter(
            self, self._node_parameters.current('diagnostics_period_s'), self._health)

    def destroy_node(self):
        """Destroy the lifecycle state machine, then the node."""
        # rclpy's state machine holds the node's handle: without this the node,
        # and its DDS participant with its threads, outlive destroy_node (and a
        # later fork of the process, as flake8's workers do, can hang).
        self._state_machine.destroy_when_not_in_use()
        super().destroy_node()

    @property
    def lifecycle_state(self):
        """Label of the primary state the node is in (or was in, during a transition)."""
        return self._lifecycle_state

    def _fail(self, reason):
        """Deactivate with an error because of a fault while active."""
        self._fault = reason
        self.get_logger().error(f'fault: {reason}; parking the output at rest')
        self.trigger_deactivate()

    def _park_output(self):
        values = self._node_parameters.values
        rest, rate = values['rest_voltage'], values['sample_rate_hz']
        publish_paced(self._publish, ramp(self._output_voltage, rest,
                                          values['max_slew_rate'] / rate), 1.0 / rate)
        # The drive is at rest once its subscribers have the ramp's end: an
        # error or a shutdown removes the publisher right after.
        self._publisher.wait_for_all_acked(_ACK_TIMEOUT)
        self._park(rest)
        self._held = rest

    def on_configure(self, state):
        """Check the parameters, build the core objects and topics; FAILURE if refused (logged)."""
        try:
            self._node_parameters.load()
        except ParameterError as error:
            self.get_logger().error(f'configure refused: {error}')
            return TransitionCallbackReturn.FAILURE
        self._set_up(self.create_lifecycle_publisher)
        if self._held is None:
            self._held = self._node_parameters.values['initial_voltage']
        self._park(self._held)
        self._fault = None
        self._lifecycle_state = 'inactive'
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Start computing from the held drive and enable the output."""
        self._start_loop()
        self._lifecycle_state = 'active'
        return LifecycleNodeMixin.on_activate(self, state)

    def on_deactivate(self, state):
        """Stop computing, ramp the output to rest, disable it; ERROR after a fault."""
        if self._fault is not None:
            return TransitionCallbackReturn.ERROR
        self._stop_loop()
        self._park_output()
        self._lifecycle_state = 'inactive'
        return LifecycleNodeMixin.on_deactivate(self, state)

    def on_cleanup(self, state):
        """Remove the topics and the core objects."""
        self._tear_down()
        self._node_parameters.unload()
        self._lifecycle_state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Park the output if it is live, then remove everything."""
        self._release(state)
        self._lifecycle_state = 'finalized'
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """Park the output if live, remove everything; the node goes to unconfigured."""
        self.get_logger().error(
            f'error processing from {state.label}: '
            + (self._fault or 'a transition failed with an error'))
        self._release(state)
        self._lifecycle_state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def _release(self, state):
        if not self._node_parameters.loaded:
            return
        self._stop_loop()
        if self._publisher.is_activated:
            self._park_output()
            LifecycleNodeMixin.on_deactivate(self, state)
        self._tear_down()
        self._node_parameters.unload()

    def _health(self):
        state = self._lifecycle_state
        if self._node_parameters.loaded:
            level, message, values = super()._health()
            if state != 'active':
                message = f'{state}; {message}'
        elif self._fault is not None:
            level, message, values = ERROR, f'{state} after a fault: {self._fault}', {}
        else:
            level, message, values = OK, state, {}
        return level, message, {'lifecycle state': state, **values}
