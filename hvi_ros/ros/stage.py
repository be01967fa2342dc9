"""
The stage runtime: a loop node is its declarations, ``configure()`` and ``update()``.

A :class:`Stage` declares its parameters (:class:`~hvi_ros.ros.parameters.ParamSpec`), its
inputs (:class:`In`) and outputs (:class:`Out`); the runtime owns the rest: the three
timings of ``time_mode``, input guards and staleness, output limits and saturation counts,
``/diagnostics``, the lifecycle (with ``autostart``), parking and faults. docs/architecture.md
describes the behaviour once.
"""

from collections import deque
from dataclasses import dataclass
from functools import partial
import math
import sys
import time

from hvi_ros.core.bumpless import ramp
from hvi_ros.core.loop_faults import LoopFaultDetector
from hvi_ros.ros.config_file import ALLOW_UNDECLARED
from hvi_ros.ros.executors import EXECUTOR_USAGE
from hvi_ros.ros.health import DIAGNOSTICS, ERROR, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameters import (
    check_initial_voltage, INITIAL_VOLTAGE, NodeParameters, ParameterError, ParamSpec,
)
from hvi_ros.ros.qos import publisher_qos, subscription_qos
from hvi_ros.ros.qos_events import QosReportingNode
from hvi_ros.ros.sample_loop import (
    collect_at_idle, DEADLINE_ERROR, DEADLINE_WARN, LoopTiming, SampleLoop,
)
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import run_node
from hvi_ros.ros.timing import follow_sim_time, FOLLOWED_CLOCK
from hvi_ros.ros.usage import FLOAT64, format_usage, loop_topic, TopicSpec
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNodeMixin, LifecyclePublisher, TransitionCallbackReturn
from std_msgs.msg import Float64

__all__ = ['DRIVE_SPECS', 'In', 'LIFECYCLE_INTERFACES', 'Out', 'Sample', 'Stage',
           'publish_paced', 'stage_main']

LIFECYCLE_INTERFACES = (
    TopicSpec('serves', '~/change_state', 'lifecycle_msgs/srv/ChangeState',
              'Run a transition: configure, activate, deactivate, cleanup, shutdown [-]'),
    TopicSpec('serves', '~/get_state', 'lifecycle_msgs/srv/GetState', 'The current state [-]'),
    TopicSpec('serves', '~/get_available_states, ~/get_available_transitions, '
              '~/get_transition_graph', 'lifecycle_msgs/srv', 'The state machine [-]'),
    TopicSpec('publishes', '~/transition_event', 'lifecycle_msgs/msg/TransitionEvent',
              'Every transition [-]'),
)
"""The lifecycle services and topic of every stage, as the help texts list them."""

AUTOSTART = ParamSpec('autostart', True, 'Configure and activate at start, as nav2 lifecycle '
                      'manager does; false waits for a supervisor [-]', read_only=True)

DRIVE_SPECS = (
    ParamSpec('rest_voltage', float(INITIAL_VOLTAGE),
              'Voltage the output ramps to on deactivation and on an error, and holds while '
              'inactive; from v_min to v_max [V]'),
    ParamSpec('fault_timeout_s', 0.5, 'Supervised (autostart false) and active: time a needed '
              'input may stay lost or rejected before the node parks its output through error '
              'processing; 0 = never [s]', low=0.0),
    ParamSpec('on_fault', 'feedforward', 'What a loop fault (docs/safety.md) latches until '
              '~/reset or a lifecycle transition: hold the drive, drive the feedforward alone, '
              'or park at rest_voltage; supervised, error processing parks [-]',
              choices=('hold', 'feedforward', 'park')),
    ParamSpec('fault_window_s', 0.2, 'Sliding window of the loop-fault rules [s]', low=0.0,
              high=0.5),
    ParamSpec('fault_fraction', 0.5, 'Share of the window at a voltage limit, off the error '
              'band, or reversing that makes a fault; 0 = no loop-fault rules [-]', low=0.0,
              high=1.0),
    ParamSpec('oscillation_band_v', 5.0, 'Error beyond which the loop is off its setpoint, '
              'for the limit-cycle rule [V]', low=0.0),
    ParamSpec('oscillation_period_samples', 40.0, 'Longest period of a limit cycle: the error '
              'crosses its band twice per period, four times at least; 0 = no limit-cycle rule '
              '[samples]', low=0.0),
    ParamSpec('chatter_step_v', 5.0, 'Smallest error change that counts in a reversal of the '
              'Nyquist-rate rule [V]', low=0.0),
)
"""Parameters of a stage whose output drives the stack."""

_ACK_TIMEOUT = Duration(seconds=1.0)
# Staleness (docs/safety.md): the timeout is this many held-peak arrival intervals (the
# peak decays over _PEAK_DECAY_NS), within the floor and the cap; an input is slower than
# the loop while its mean interval is beyond _SLOW (and until it is below _SLOW_END) times
# the loop's period, judged from _RATE_ARRIVALS on.
_TIMEOUT_INTERVALS, _PEAK_DECAY_NS, _SLOW, _SLOW_END, _RATE_ARRIVALS = 4.0, 1e9, 2.0, 1.25, 8
_CLAIM_PERIOD_S = 0.1  # how often a drive stage counts its drive topic's publishers
_SHARED_INPUT = 'its messages are ignored until one publisher is left (docs/safety.md)'
_SHARED_OUTPUT = 'another node publishes it too; a driver takes neither (docs/safety.md)'


@dataclass(frozen=True)
class In:
    """
    One input of a stage: a topic whose samples are guarded, queued or aged.

    Parameters
    ----------
    topic : str
        Relative name (or ``/clock``).
    note : str
        What this end does with it, for the help text.
    needed : callable, optional
        ``needed(values) -> bool``: whether the current parameters need it (lockstep waits
        for it; its staleness is judged); None = always.
    exists : callable, optional
        ``exists(values) -> bool``: whether it is subscribed at all; None = always.
    trigger : bool
        Triggered timing: its arrival runs a sample.
    aligned : bool
        Lockstep: one message per sample; False holds the latest value.
    on_bad : str
        Lockstep: a rejected sample is ``'hold'`` (the last good value) or ``'invalid'``
        (not fresh for that sample).
    out_of_range : str
        The guard's action outside ``limits``: ``'pass'`` (counted), ``'clamp'``, ``'reject'``.
    limits : callable, optional
        ``limits(values) -> (low, high)``.
    initial : callable, optional
        ``initial(values) -> float``: the value before the first sample (NaN by default).
    stale_text, missing_text : str
        The condition logged while it is stale (judged only if given) or never received.
    episodes_key : str
        Diagnostics key that counts the times it went stale.
    exclusive : bool
        One publisher only: while it has more, its messages are ignored and counted (ERROR).
    qos_param : str
        Parameter with the subscription's reliability.
    qos : rclpy.qos.QoSProfile, optional
        A fixed subscription profile instead of the time mode's (an optional external input).
    timings : tuple of str
        The timings that subscribe it.
    msg : type
        Message type; ``read(msg)`` gives the float (``msg.data`` by default).

    """

    topic: str
    note: str = ''
    needed: object = None
    exists: object = None
    trigger: bool = False
    aligned: bool = True
    on_bad: str = 'hold'
    out_of_range: str = 'pass'
    limits: object = None
    initial: object = None
    stale_text: str = ''
    missing_text: str = ''
    episodes_key: str = ''
    exclusive: bool = False
    qos_param: str = ''
    qos: object = None
    timings: tuple = ('lockstep', 'realtime', 'triggered')
    msg: type = Float64
    read: object = None


@dataclass(frozen=True)
class Out:
    """
    One output of a stage.

    Parameters
    ----------
    topic : str
        Relative name of the Float64 topic.
    note : str
        What this end publishes, for the help text.
    drive : bool
        A drive voltage: kept within ``[v_min, v_max]``, counted at the limits, parked at
        ``rest_voltage`` on deactivation and on a fault.
    exists : callable, optional
        ``exists(values) -> bool``; None = always.

    """

    topic: str
    note: str = ''
    drive: bool = False
    exists: object = None


class Sample:
    """The inputs of one sample: ``x[topic]`` its value, ``x.fresh[topic]``, ``x.received``."""

    __slots__ = ('index', 'values', 'fresh', 'received')

    def __init__(self, index, values, fresh, received):
        self.index, self.values, self.fresh, self.received = index, values, fresh, received

    def __getitem__(self, topic):
        return self.values[topic]


def publish_paced(publish, values, period):
    """
    Publish values one per period on absolute steady-clock deadlines, the first at once.

    Parameters
    ----------
    publish : callable
        ``publish(value)``.
    values : sequence of float
        What to publish, in order.
    period : float
        Time between two values [s].

    """
    start = time.monotonic()
    for index, value in enumerate(values):
        delay = start + index * period - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        publish(value)


def _check_start(values):
    # initial_voltage binds at configure only: the limits may move later.
    if 'initial_voltage' in values:
        check_initial_voltage(values)


def _holds(predicate, values):
    return predicate is None or predicate(values)


class Stage(LifecycleNodeMixin, QosReportingNode):
    """
    A lifecycle node of the loop, built from its class's declarations.

    A subclass sets ``name``, ``params``, ``inputs``, ``outputs`` (and ``extra_interfaces``,
    ``timeout_param``, ``timeout_cap_param``) and overrides :meth:`configure` and :meth:`update`;
    :meth:`rest`, :meth:`activate`, :meth:`carry` and :meth:`health_items` are optional.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``parameter_overrides``, ...).

    Raises
    ------
    hvi_ros.ros.parameters.ParameterError
        If a parameter cannot be declared, or autostart's parameters are refused.

    """

    name = ''
    params = ()
    inputs = ()
    outputs = ()
    extra_interfaces = ()
    timeout_param = ''
    timeout_cap_param = ''

    def __init__(self, **kwargs):
        QosReportingNode.__init__(self, self.name, **kwargs)
        LifecycleNodeMixin.__init__(self)
        self.exit_code = 0
        self.core = None
        self.lifecycle_state = 'unconfigured'
        self._fault = self._tripped = self._detector = self._detector_settings = None
        self._fault_input, self._faults = '', 0
        self._held = None
        self._node_parameters = NodeParameters(self, self.all_params(), self._checked_build,
                                               self._on_change, check_start=_check_start,
                                               deferred=True)
        self.health = HealthReporter(
            self, self._node_parameters.current('diagnostics_period_s'), self._health)
        self._autostarting = self._node_parameters.current('autostart')
        if self._autostarting:
            self._node_parameters.load()  # a refusal ends the process with its reason
            self.trigger_configure()
            self.trigger_activate()
        self._autostarting = False

    # -- what a stage provides -------------------------------------------------------------

    @staticmethod
    def configure(values):
        """Return the core object for checked parameter values (pure); raise ``ValueError``."""
        raise NotImplementedError

    def update(self, core, x):
        """Return the output(s) of one sample (:class:`Sample` ``x``), or None for none."""
        raise NotImplementedError

    def rest(self, core, voltage):
        """Put the core at rest at a voltage (a drive stage)."""

    def activate(self, core, held):
        """Start computing from the held output ``held``; None: from the rest of configure."""

    def carry(self, old, new, changed):
        """Return the core to use after a parameter change: ``new`` with ``old``'s state."""
        new.carry_state_from(old)
        return new

    def health_items(self, core):
        """Return ``(problems, items)``: texts that make a WARN, and diagnostic key/values."""
        return [], {}

    def loop_error(self, core, x):
        """Return a drive stage's error of this sample in volts, NaN if none (fault rules)."""
        return math.nan

    def open_loop(self, core, x):
        """Return a drive stage's drive without feedback (``on_fault: feedforward``), or None."""
        return None

    def stage_inputs(self, values):
        """Return the inputs for these parameters: the class's, unless topics follow them."""
        return self.inputs

    def stage_outputs(self, values):
        """Return the outputs for these parameters: the class's, unless topics follow them."""
        return self.outputs

    # -- parameters ------------------------------------------------------------------------

    @classmethod
    def all_params(cls):
        """Return every parameter of the stage, its own and the runtime's."""
        return tuple(cls.params) + (AUTOSTART, ALLOW_UNDECLARED)

    @property
    def values(self):
        """Give the checked current parameter values by name; empty while unconfigured."""
        return self._node_parameters.values

    def _checked_build(self, values):
        if any(out.drive for out in self.outputs) and not values['autostart']:
            # A supervised node parks there; an autostarted one parks within the live limits.
            v_min, v_max, rest = values['v_min'], values['v_max'], values['rest_voltage']
            if not v_min <= rest <= v_max:
                raise ValueError(f'rest_voltage {rest!r} V is outside [v_min, v_max] = '
                                 f'[{v_min!r}, {v_max!r}] V')
        if any(out.drive for out in self.outputs):
            for name in ('fault_window_s', 'oscillation_band_v', 'chatter_step_v'):
                if values[name] <= 0.0:
                    raise ValueError(f'{name} must be > 0, got {values[name]!r}')
        return self.configure(values)

    def _on_change(self, candidate, changed):
        self.core = self.carry(self.core, candidate, changed)
        self._set_ranges()
        if self._lockstep and self.lifecycle_state == 'active':
            self._drain()  # a change that needs fewer inputs may complete queued samples

    def _set_ranges(self):
        values = self.values
        for spec, guard in zip(self._inputs, self._input_guards):
            if spec.limits is not None:
                guard.set_range(*spec.limits(values))
        self._needed = [_holds(spec.needed, values) for spec in self._inputs]
        self._limits = (values['v_min'], values['v_max']) if self._drives else None
        floor_s = (values[self.timeout_param] if self.timeout_param else 0.0) or math.inf
        cap_s = values[self.timeout_cap_param] if self.timeout_cap_param else floor_s
        # 0 = never stale; the cap is never below the floor.
        self._floor_ns, self._cap_ns = floor_s * 1e9, max(cap_s, floor_s) * 1e9
        self._period_ns = 1e9 / values['sample_rate_hz']
        if self._tripped is None:  # a latched fault keeps its report until released
            self._new_detector(force=False)

    def _new_detector(self, force=True):
        # A change of the rules' settings restarts the window; other changes keep it.
        values = self.values
        settings = self._drives and values['fault_fraction'] > 0.0 and (
            max(1, round(values['fault_window_s'] * values['sample_rate_hz'])),
            values['oscillation_band_v'], values['oscillation_period_samples'],
            values['fault_fraction'], values['chatter_step_v'])
        if force or settings != self._detector_settings:
            self._detector_settings = settings
            self._detector = LoopFaultDetector(*settings) if settings else None

    # -- lifecycle -------------------------------------------------------------------------

    def on_configure(self, state):
        """Check the parameters, build the core and the topics; FAILURE if refused."""
        try:
            if not self._node_parameters.loaded:
                self._node_parameters.load()
        except ParameterError as error:
            self.get_logger().error(f'configure refused: {error}')
            return TransitionCallbackReturn.FAILURE
        values = self.values
        schedule_node(self, values)
        self.core = self._node_parameters.candidate
        self._mode = values['time_mode']
        self._lockstep = self._mode == 'lockstep'
        follow_sim_time(self, self._mode, values.get('follow_clock', False))
        self._create_outputs(values)
        self._create_inputs(values)
        self._set_ranges()
        self._samples = self._saturated = self._saturated_run = 0
        self._conditions = ()
        self._stale_since_ns, self._stale_for_ns = None, 0
        self._sampling = None
        self._supervised = self._drives and not values['autostart']
        if self._drives:
            if self._held is None:
                self._held = values['initial_voltage']
            self.rest(self.core, self._held)
        self._fault = self._tripped = None
        self.lifecycle_state = 'inactive'
        return TransitionCallbackReturn.SUCCESS

    def _create_outputs(self, values):
        qos = publisher_qos(self._mode)
        self._outputs = [out for out in self.stage_outputs(values) if _holds(out.exists, values)]
        # create_lifecycle_publisher would bypass this class's create_publisher (QoS reports).
        publishers = [self.create_publisher(Float64, out.topic, qos,
                                            publisher_class=LifecyclePublisher)
                      for out in self._outputs]
        for publisher in publishers:
            self.add_managed_entity(publisher)
        # The last output is the stage's primary one (the drive of a drive stage).
        self._extra_publishers, self._publisher = publishers[:-1], publishers[-1]
        self._messages = [Float64() for _ in self._outputs]
        self._drives = any(out.drive for out in self._outputs)
        self._contested = {}  # topic -> publishers, of a topic that must have one
        self._drive_topic = self._publisher.topic_name
        self._claim_every = max(1, round(values['sample_rate_hz'] * _CLAIM_PERIOD_S))

    def _create_inputs(self, values):
        self._inputs = [spec for spec in self.stage_inputs(values)
                        if self._mode in spec.timings and _holds(spec.exists, values)]
        logger = self.get_logger()
        count = len(self._inputs)
        self._input_guards = [
            InputGuard(spec.topic, logger, out_of_range=spec.out_of_range,
                       initial=math.nan if spec.initial is None else spec.initial(values))
            for spec in self._inputs]
        self.latest = {spec.topic: guard.last_good
                       for spec, guard in zip(self._inputs, self._input_guards)}
        self._received_ns = [None] * count
        self._bad_since_ns = [None] * count
        self._stale = [False] * count
        self._lost, self._slow = [False] * count, [False] * count
        self._interval_ns, self._peak_ns = [None] * count, [None] * count
        self._quick, self._arrivals = [True] * count, [0] * count
        self._episodes = [0] * count
        self._ignored = [0] * count
        self._queues = [deque() for _ in range(count)]
        self._owed = [0] * count
        first_trigger = next((k for k, spec in enumerate(self._inputs) if spec.trigger), None)
        self._trigger = None if self._mode != 'triggered' else first_trigger
        self._latency_input = None if self._lockstep else first_trigger
        self._subscriptions_of_loop = [
            self.create_subscription(
                spec.msg, spec.topic, partial(self._on_message, index),
                spec.qos or subscription_qos(self._mode, values[spec.qos_param]
                                             if spec.qos_param else 'reliable'))
            for index, spec in enumerate(self._inputs)]

    def on_activate(self, state):
        """Start the timing of ``time_mode`` from the held output and enable the outputs."""
        self._active_since_ns = time.monotonic_ns()
        self._timing = LoopTiming(self._active_since_ns)
        # The autostart's activation starts from the rest state that configure set.
        self.activate(self.core, None if self._autostarting else self._held)
        self._clear_trip()
        if not self._lockstep:  # clocked, or the fallback clock of a triggered stage
            self._sampling = SampleLoop(self, self.values['sample_rate_hz'], self._on_sample)
        self.lifecycle_state = 'active'
        result = LifecycleNodeMixin.on_activate(self, state)
        if self._lockstep:
            self.start_lockstep()
        return result

    def start_lockstep(self):
        """Start a lockstep run once active (the time master publishes its first sample)."""
        self._drain()

    def on_deactivate(self, state):
        """Stop computing, park a drive at rest, disable the outputs; ERROR after a fault."""
        if self._fault is not None:
            return TransitionCallbackReturn.ERROR
        self._stop_sampling()
        self._park()
        self.lifecycle_state = 'inactive'
        return LifecycleNodeMixin.on_deactivate(self, state)

    def on_cleanup(self, state):
        """Remove the topics and the core."""
        self._tear_down()
        self.lifecycle_state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Park a live drive, then remove everything."""
        self._release(state)
        self.lifecycle_state = 'finalized'
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """Park a live drive, remove everything; the node goes to unconfigured."""
        self.get_logger().error(f'error processing from {state.label}: '
                                + (self._fault or 'a transition failed with an error'))
        self._release(state)
        self.lifecycle_state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def at_stop(self):
        """Shut an active node down out of lockstep, its drive parked, before the process ends."""
        if self.lifecycle_state == 'active' and not self._lockstep:
            self.trigger_shutdown()

    def destroy_node(self):
        """Shut down (a live drive parks first), destroy the state machine, then the node."""
        if self.lifecycle_state in ('inactive', 'active'):
            self.trigger_shutdown()  # Ctrl-C of the process included
        # rclpy's state machine holds the node's handle: without this the node and its DDS
        # participant outlive destroy_node (and a later fork of the process can hang).
        self._state_machine.destroy_when_not_in_use()
        super().destroy_node()

    def _release(self, state):
        if not self._node_parameters.loaded:
            return
        self._stop_sampling()
        if self._publisher.is_activated:
            self._park()
            LifecycleNodeMixin.on_deactivate(self, state)
        self._tear_down()

    def _tear_down(self):
        self._stop_sampling()
        for subscription in self._subscriptions_of_loop:
            self.destroy_subscription(subscription)
        for publisher in (*self._extra_publishers, self._publisher):
            self.destroy_lifecycle_publisher(publisher)
        self.core = None
        self._node_parameters.unload()

    def _stop_sampling(self):
        if getattr(self, '_sampling', None) is not None:
            self._sampling.destroy()
            self._sampling = None

    def _park(self):
        if not self._drives:
            return
        values = self.values
        rest = min(max(values['rest_voltage'], values['v_min']), values['v_max'])
        rate = values['sample_rate_hz']
        publish_paced(self.publish_output, ramp(self._held, rest,
                                                values['max_slew_rate'] / rate), 1.0 / rate)
        # The drive is at rest once its subscribers have the ramp's end: an error or a
        # shutdown removes the publisher right after.
        self._publisher.wait_for_all_acked(_ACK_TIMEOUT)
        self.rest(self.core, rest)
        self._held = rest

    def fail(self, reason, stale_input=''):
        """Deactivate with an error because of a fault while active; name a stale input."""
        self._fault, self._fault_input = reason, stale_input
        self._faults += 1
        self.get_logger().error(f'fault: {reason}; parking the output at rest')
        self.trigger_deactivate()

    def _trip(self, reason):
        action = self.values['on_fault']
        if self._supervised:
            self.fail(reason)
        else:
            self._tripped = action, reason
            self.get_logger().error(f'fault: {reason}; drive latched on {action} until ~/reset '
                                    'or a lifecycle transition')
        self.health.publish()  # at once, not at the next period

    def _clear_trip(self):
        self._tripped = None
        self._new_detector()

    def clear_fault(self):
        """Release a latched loop fault and resume bumplessly from the held drive; False: none."""
        if self._tripped is None:
            return False
        self.get_logger().info(f'fault cleared: resuming from {self._held:.6g} V')
        self._clear_trip()
        self.activate(self.core, self._held)
        return True

    def _protect(self, x):
        # One drive per sample, as the loop's, so lockstep stays in step.
        values, held = self.values, self._held
        target = {'hold': held, 'park': values['rest_voltage'],
                  'feedforward': self.open_loop(self.core, x)}[self._tripped[0]]
        step = values['max_slew_rate'] / values['sample_rate_hz'] or math.inf
        target = held if target is None or not math.isfinite(target) else target
        return (None,) * (len(self._outputs) - 1) + (held + min(max(target - held, -step), step),)

    # -- inputs and timing -----------------------------------------------------------------

    def _claim(self, topic, publishers, consequence):
        """Track a topic that must have one publisher; return whether it has more (an ERROR)."""
        if publishers > 1:
            if topic not in self._contested:
                self.get_logger().error(f'{topic} has {publishers} publishers: {consequence}')
            self._contested[topic] = publishers
            return True
        if self._contested.pop(topic, None) is not None:
            self.get_logger().info(f'{topic} has one publisher again')
        return False

    def _on_message(self, index, msg):
        spec, guard = self._inputs[index], self._input_guards[index]
        if spec.exclusive and self._claim(
                spec.topic, self._subscriptions_of_loop[index].get_publisher_count(),
                _SHARED_INPUT):
            self._ignored[index] += 1
            return
        value = guard.check(spec.read(msg) if spec.read is not None else msg.data)
        if guard.in_burst:
            if self._bad_since_ns[index] is None:
                self._bad_since_ns[index] = time.monotonic_ns()
        else:
            self._bad_since_ns[index] = None
        if self._lockstep:
            self._on_lockstep(index, value)
            return
        now_ns = time.monotonic_ns()
        if not guard.in_burst:  # a rejected sample is not taken: the last good one ages
            self.latest[spec.topic] = value
            if self._received_ns[index] is not None:
                self._note_interval(index, now_ns - self._received_ns[index])
            self._received_ns[index] = now_ns
        if index == self._trigger and self.lifecycle_state == 'active':
            # Every trigger is a sample, a rejected one too, as in lockstep.
            x = self._sample_now(None, now_ns)
            if guard.in_burst and spec.on_bad == 'invalid':
                x.values[spec.topic], x.fresh[spec.topic] = math.nan, False
            self._run(x)
            collect_at_idle()

    def _on_lockstep(self, index, value):
        spec = self._inputs[index]
        if spec.on_bad == 'invalid' and self._input_guards[index].in_burst:
            value = math.nan  # marks this sample's value invalid
        self.latest[spec.topic] = value
        if not spec.aligned:
            return
        if self._owed[index]:
            self._owed[index] -= 1
            return
        self._queues[index].append(value)
        if self.lifecycle_state == 'active':
            self._drain()

    def _drain(self):
        """Lockstep: run every sample whose needed inputs have all arrived."""
        queues = self._queues
        gating = [k for k, spec in enumerate(self._inputs) if spec.aligned and self._needed[k]]
        while gating and all(queues[k] for k in gating):
            values = {}
            for index, spec in enumerate(self._inputs):
                if not spec.aligned:
                    value = self.latest[spec.topic]
                elif queues[index]:
                    value = queues[index].popleft()
                else:
                    self._owed[index] += 1  # not needed now: its message is dropped on arrival
                    value = math.nan
                values[spec.topic] = value
            fresh = {topic: math.isfinite(value) for topic, value in values.items()}
            self._run(Sample(self._samples, values, fresh, fresh))

    def _on_sample(self, index, now_ns):
        if self.lifecycle_state != 'active':
            return  # a wake-up the executor had queued before the clock was destroyed
        if self._trigger is not None and self._fresh(self._trigger, now_ns):
            return  # triggered timing: the trigger runs the samples while it is fresh
        self._run(self._sample_now(index, now_ns))

    def _note_interval(self, index, interval_ns):
        # An outage counts as the cap at most: the mean follows the rate, the peak holds the
        # longest recent interval (decaying) for the timeout.
        self._quick[index] = interval_ns <= self._cap_ns
        self._arrivals[index] += 1
        interval_ns = min(interval_ns, self._cap_ns)
        mean, peak = self._interval_ns[index], self._peak_ns[index]
        if mean is None:
            self._interval_ns[index] = self._peak_ns[index] = interval_ns
            return
        self._interval_ns[index] = mean + (interval_ns - mean) / 8.0
        self._peak_ns[index] = max(interval_ns, peak + (interval_ns - peak) * min(
            1.0, interval_ns / _PEAK_DECAY_NS))

    def _timeout_ns(self, index):
        peak = self._peak_ns[index]
        if peak is None:
            return self._floor_ns  # the rate is not known yet
        return max(self._floor_ns, min(_TIMEOUT_INTERVALS * peak, self._cap_ns))

    def _fresh(self, index, now_ns):
        received = self._received_ns[index]
        return received is not None and now_ns - received <= self._timeout_ns(index)

    def _judge(self, index, now_ns):
        # Hysteresis: stale past the timeout, fresh again at an arrival within the cap of
        # the one before (a sensor slower than the cap stays stale).
        fresh = self._fresh(index, now_ns) and (not self._lost[index] or self._quick[index])
        self._lost[index] = not fresh
        mean = self._interval_ns[index]
        period = self._period_ns
        if self._trigger is not None and self._interval_ns[self._trigger] is not None:
            period = self._interval_ns[self._trigger]  # triggered: the trigger's rate
        if index != self._trigger and self._arrivals[index] >= _RATE_ARRIVALS:
            self._slow[index] = mean > (_SLOW_END if self._slow[index] else _SLOW) * period
        return fresh

    def _sample_now(self, index, now_ns):
        values, fresh, received, conditions = {}, {}, {}, []
        stale = False
        for k, spec in enumerate(self._inputs):
            topic = spec.topic
            values[topic] = self.latest[topic]
            received[topic] = self._received_ns[k] is not None
            fresh[topic] = (self._judge(k, now_ns) if spec.stale_text
                            else self._fresh(k, now_ns))
            stale_now = bool(spec.stale_text) and self._needed[k] and not fresh[topic]
            if stale_now and not self._stale[k]:
                self._episodes[k] += 1
            self._stale[k] = stale_now
            if spec.missing_text and not received[topic]:
                conditions.append(spec.missing_text)
            elif stale_now:
                conditions.append(spec.stale_text)
                stale = True
            if self._slow[k] and self._needed[k]:
                conditions.append(f'{topic} slower than the loop')
        self._track(tuple(conditions), stale, now_ns)
        return Sample(self._samples if index is None else index, values, fresh, received)

    def _track(self, conditions, stale, now_ns):
        if conditions != self._conditions:
            self._conditions = conditions
            if conditions:
                self.get_logger().warning('; '.join(conditions))
            else:
                self.get_logger().info('all inputs fresh')
        if not stale:
            self._stale_since_ns, self._stale_for_ns = None, 0
        elif self._stale_since_ns is None:
            self._stale_since_ns = now_ns
        else:
            self._stale_for_ns = now_ns - self._stale_since_ns
        self._check_fault(now_ns)

    def _check_fault(self, now_ns):
        if not self._supervised:
            return
        timeout_s = self.values['fault_timeout_s']
        if timeout_s <= 0.0:
            return
        limit_ns = timeout_s * 1e9
        for k, spec in enumerate(self._inputs):
            if not self._needed[k]:
                continue
            bad = self._bad_since_ns[k]
            if bad is not None and now_ns - max(bad, self._active_since_ns) > limit_ns:
                self.fail(f'{spec.topic} rejected for more than {timeout_s:g} s')
                return
            received = self._received_ns[k]
            # A sensor that has not published yet (a graph still starting) is no fault.
            if (spec.stale_text and received is not None
                    and now_ns - max(received, self._active_since_ns) > limit_ns):
                self.fail(f'no fresh {spec.topic} for more than {timeout_s:g} s', spec.topic)
                return

    def _run(self, x):
        if self.lifecycle_state != 'active':
            return  # a fault found while sampling has parked the node
        result = self.update(self.core, x) if self._tripped is None else self._protect(x)
        if result is None:
            return
        if not isinstance(result, tuple):
            result = (result,)
        self._samples += 1
        self._timing.sample(time.monotonic_ns(), None if self._latency_input is None
                            else self._received_ns[self._latency_input])
        fault = None
        if self._drives and self._samples % self._claim_every == 0 and self._claim(
                self._outputs[-1].topic, self.count_publishers(self._drive_topic),
                _SHARED_OUTPUT) and self._tripped is None:
            fault = f'another publisher on {self._outputs[-1].topic}'  # latched as a loop fault
        for out, publisher, msg, value in zip(self._outputs,
                                              (*self._extra_publishers, self._publisher),
                                              self._messages, result):
            if value is None:
                continue
            if out.drive:
                value, found = self._limited(value, x)
                fault = fault or found
            msg.data = value
            publisher.publish(msg)
        if fault is not None:
            self._trip(fault)  # after this sample's drive is out
        elif self._tripped is not None:
            self.rest(self.core, self._held)  # the core follows the drive it did not compute

    def _limited(self, voltage, x):
        v_min, v_max = self._limits
        voltage = min(max(voltage, v_min), v_max)
        at_limit = not v_min < voltage < v_max
        if at_limit:
            self._saturated += 1
            self._saturated_run += 1
        else:
            self._saturated_run = 0
        self._held = voltage
        if self._detector is None or self._tripped is not None:
            return voltage, None
        return voltage, self._detector.step(self.loop_error(self.core, x), at_limit)

    def publish_output(self, value):
        """Publish a value on the primary output at once, outside a sample."""
        msg = self._messages[-1]
        msg.data = value
        self._publisher.publish(msg)

    # -- health ----------------------------------------------------------------------------

    def _health(self):
        state = self.lifecycle_state
        if not self._node_parameters.loaded or self.core is None:
            if self._fault is not None:
                return ERROR, f'{state} after a fault: {self._fault}', {
                    'lifecycle state': state, 'faults': self._faults,
                    'stale input': self._fault_input or 'none'}
            return OK, state, {'lifecycle state': state}
        values = self.values
        problems, items = self.health_items(self.core)
        report = {'lifecycle state': state, 'time_mode': self._mode,
                  'samples': self._samples, **items}
        for guard in self._input_guards:
            report.update(guard.items())
        report.update({f'{spec.topic} ignored': ignored for spec, ignored
                       in zip(self._inputs, self._ignored) if spec.exclusive})
        report.update({f'{topic} publishers': count for topic, count in self._contested.items()})
        rate = values['sample_rate_hz']
        lasting = []
        if self._drives:
            saturated_s = self._saturated_run / rate  # samples: lockstep counts simulated time
            report.update({'saturated samples': self._saturated,
                           'saturated fraction': self._saturated / max(self._samples, 1),
                           'saturated for [s]': saturated_s})
            lasting.append(('drive at a voltage limit', saturated_s))
        if any(spec.stale_text for spec in self._inputs):
            stale_s = self._stale_for_ns * 1e-9
            report.update({'stale inputs': '; '.join(self._conditions) or 'none',
                           'stale for [s]': stale_s})
            report.update({spec.episodes_key: count for spec, count in
                           zip(self._inputs, self._episodes) if spec.episodes_key})
            lasting.append(('inputs stale', stale_s))
        for k, spec in enumerate(self._inputs):
            if spec.stale_text and self._interval_ns[k] is not None:
                report.update({f'{spec.topic} rate [Hz]': 1e9 / max(self._interval_ns[k], 1.0),
                               f'{spec.topic} timeout [s]': self._timeout_ns(k) * 1e-9})
        if state == 'active':
            report.update(self._timing.items(time.monotonic_ns()))
        detector, missed, late = self._detector, 0.0, 0.0
        if detector is not None and detector.fault is not None:
            report.update({'loop fault': detector.fault, 'fault onset sample': detector.onset,
                           'fault found at sample': detector.found_at,
                           'fault found after [s]': (detector.found_at - detector.onset) / rate})
        if self._sampling is not None:
            report.update(self._sampling.grid.items())
        if self._mode == 'realtime' and self._sampling is not None:
            # Clocked samples only: a triggered stage's clock stands by while its trigger runs.
            missed, late, achieved = self._sampling.grid.window()
            report['achieved rate [Hz]'] = achieved
        problems = list(self._conditions) + problems + [
            f'rejecting {guard.name}' for guard in self._input_guards if guard.in_burst]
        limit = values.get('error_after_s', 0.0)
        lasting = [f'{what} for {seconds:.3g} s' for what, seconds in lasting
                   if limit > 0.0 and seconds > limit]
        lasting += [f'{topic} has {count} publishers' for topic, count in self._contested.items()]
        prefix = '' if state == 'active' else f'{state}; '
        if self._tripped is not None:
            lasting.insert(0, f'fault: {self._tripped[1]}; drive on {self._tripped[0]} until '
                           '~/reset')
        if missed > DEADLINE_WARN:
            (lasting if missed > DEADLINE_ERROR else problems).append(
                f'{missed:.0%} of deadlines missed: {achieved:.6g} Hz of {rate:g} Hz achieved')
        if late > DEADLINE_ERROR:
            problems.append(f'{late:.0%} of samples late by more than half a period')
        if lasting:
            return ERROR, prefix + '; '.join(lasting + problems), report
        if problems:
            return WARN, prefix + '; '.join(problems), report
        return OK, prefix + 'running', report

    # -- help ------------------------------------------------------------------------------

    @classmethod
    def interfaces(cls):
        """Return the stage's topics and services as :class:`TopicSpec` rows, for help and docs."""
        rows = []
        for spec in cls.inputs:
            if spec.msg is Float64:
                rows.append(_float64_row('subscribes', spec.topic, spec.note))
            else:
                interface = f'{spec.msg.__module__.partition(".")[0]}/msg/{spec.msg.__name__}'
                rows.append(TopicSpec('subscribes', spec.topic, interface, spec.note))
        rows += [_float64_row('publishes', out.topic, out.note) for out in cls.outputs]
        rows += list(cls.extra_interfaces)
        if any(spec.name == 'follow_clock' for spec in cls.params):
            rows.append(FOLLOWED_CLOCK)
        return tuple(rows) + (DIAGNOSTICS,) + LIFECYCLE_INTERFACES


def _float64_row(direction, topic, note):
    try:
        return loop_topic(direction, topic, note)
    except KeyError:
        return TopicSpec(direction, topic, FLOAT64, note)


def stage_main(cls):
    """
    Return the ``main(args=None)`` of a stage's executable.

    Parameters
    ----------
    cls : type
        A :class:`Stage` subclass.

    Returns
    -------
    callable
        ``main(args=None)``: runs the stage as :func:`hvi_ros.ros.spin.run_node` does, with
        the help text of its declarations, and returns the exit code.

    """
    def main(args=None):
        usage = format_usage(cls.name, sys.modules[cls.__module__].__doc__, cls.all_params(),
                             cls.interfaces(), options=(EXECUTOR_USAGE,))
        return run_node(cls, args, usage=usage)

    main.__doc__ = f'Run the {cls.name} executable and return its exit code.'
    return main
