"""
Hybrid controller node: feedforward plus PI, eqs. (20)-(21).

Subscribes ``displacement_setpoint`` [m], ``feedforward_voltage`` [V] and
``measured_displacement`` [m]; publishes ``drive_voltage`` [V]
(std_msgs/Float64) from :class:`hvi_ros.core.controller.HybridControlLaw`.
``mode`` is one of ``open_loop``, ``feedforward``, ``pi`` and ``hybrid``
and may change at run time; the PI parameters use control_toolbox's names.

The PI compares the measurement with the setpoint of the measurement's own
instant: ``measurement_delay_s`` back in the setpoint history (0 in
lockstep, where message k of ``displacement_setpoint`` and of
``measured_displacement`` are both of the instant ``t_k``; in real time the
measurement's latency). The loop's delay from the drive to the output is the
feedforward compensator's to remove, by prediction. ``max_slew_rate`` is
part of the PI's limits, so its anti-windup knows it.

Lockstep: every input is queued in order, and one output is computed as
soon as one message of each input the mode REQUIRES is queued (the setpoint
always, the feedforward in ``feedforward`` and ``hybrid``, the measurement
in ``pi`` and ``hybrid``). An input the mode does not need is taken if it
is there; if it comes later it is dropped, so the queues stay aligned
sample for sample when the mode changes.

Real time: each deadline of the sample clock at ``sample_rate_hz``
(:mod:`hvi_ros.ros.sample_loop`) uses the latest inputs, whose ages are
measured on the monotonic clock (a jump of the ROS clock cannot make a stale
input fresh), and the output is always within ``[v_min, v_max]``:

* no setpoint yet: the last drive voltage is held (``initial_voltage`` at
  first);
* a measurement older than ``sensor_timeout_s`` (or none): the law runs
  with the measurement marked invalid, so the PI holds its integral and
  drops its proportional term (feedforward plus frozen integral);
* in ``feedforward`` and ``hybrid``, a feedforward voltage older than
  ``sensor_timeout_s`` (or none): the linear voltage ``(y_d - y0) / k_v``
  stands in for it.

Each change of these conditions is logged once.

Health (``/diagnostics``): WARN while an input is stale or rejected; ERROR
when the drive has stayed at a voltage limit, or an input the mode needs
has stayed stale (real time), without a break for longer than
``error_after_s`` (saturation is counted in samples, so in lockstep in
simulated time).

Input checks (:class:`hvi_ros.ros.input_guard.InputGuard`, logged once
per burst, counted in the health report): a non-finite setpoint or
feedforward voltage is replaced by the last good one (none yet: the drive
is held); a feedforward voltage outside ``[v_min, v_max]`` is clamped into
it; a setpoint outside the linear reach ``y0 + k_v [v_min, v_max]`` is
used as it is (the drive saturates, the anti-windup holds the integral) and
counted. A non-finite measurement marks the measurement invalid for that
sample in lockstep (feedforward plus frozen integral); in real time it is
not taken, so the last good one is used until it goes stale. In lockstep a
rejected sample still counts as that sample's message, so the queues stay
aligned.

Service ``~/reset`` (std_srvs/Trigger) clears the PI integral without a
jump in the drive: the integral accumulated so far decays to zero with
``reset_time_constant_s`` while the PI goes on integrating new errors
(:class:`hvi_ros.core.bumpless.IntegralBleed`); in closed loop the integral
rebuilds only as far as the errors after the reset call for. The response
gives the integral that is being cleared, in volts. It refuses, with the
reason, in ``open_loop`` and ``feedforward``, which have no integral.

A change of ``v_min`` or ``v_max`` applies from the next sample: the last
drive voltage is clamped into the new limits at once, so the slew limit
cannot hold the drive outside them. Parameter changes are
bumpless: new gains keep the integral (the proportional change is absorbed
by it), and a switch into ``pi`` or ``hybrid`` sets the integral so that the
drive continues from its last value.
"""

from collections import deque
from functools import partial
import math
import sys
import time

from hvi_ros.core.bumpless import holding_integral, IntegralBleed
from hvi_ros.core.controller import CONTROL_MODES, HybridControlLaw, MAX_MEASUREMENT_DELAY
from hvi_ros.core.pi import ANTIWINDUP_STRATEGIES, PIParams
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI
from hvi_ros.ros.health import DIAGNOSTICS, ERROR, HealthReporter, OK, WARN
from hvi_ros.ros.input_guard import InputGuard
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_initial_voltage, check_voltage_limits, initial_voltage_spec,
    loop_specs, ParamSpec, voltage_limit_specs,
)
from hvi_ros.ros.qos import RELIABILITY_CHOICES, subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import FOLLOWED_CLOCK
from hvi_ros.ros.usage import loop_topic, TopicSpec
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

__all__ = ['HybridController', 'NODE_NAME', 'PARAMETERS', 'TOPICS', 'main']

NODE_NAME = 'hybrid_controller'

PARAMETERS = (
    ParamSpec('mode', 'hybrid', 'Control law [-]', choices=CONTROL_MODES),
    ParamSpec('p', DEFAULT_PI.p, 'Proportional gain on the error in volts, eq. (21) [-]',
              low=0.0),
    ParamSpec('i', DEFAULT_PI.i, 'Integral gain [1/s]', low=0.0),
    ParamSpec('i_clamp_min', DEFAULT_PI.i_clamp_min,
              'Lower limit of the integral term; -.inf = none [V]', finite=False),
    ParamSpec('i_clamp_max', DEFAULT_PI.i_clamp_max,
              'Upper limit of the integral term; .inf = none [V]', finite=False),
    ParamSpec('antiwindup_strategy', DEFAULT_PI.antiwindup_strategy,
              'Anti-windup of the integral at the voltage limits [-]',
              choices=ANTIWINDUP_STRATEGIES),
    ParamSpec('tracking_time_constant', DEFAULT_PI.tracking_time_constant,
              'Back-calculation time constant; 0 = p / i [s]', low=0.0),
    *bouc_wen_specs(CALIBRATED_HYSTERESIS, 'identified model', names=('k_v', 'y0')),
    *voltage_limit_specs(CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max, 'drive'),
    ParamSpec('max_slew_rate', 0.0, 'Largest rate of change of the drive; 0 = no limit [V/s]',
              low=0.0),
    ParamSpec('reset_time_constant_s', 0.01,
              'Time constant with which ~/reset removes the integral [s], > 0', low=0.0),
    ParamSpec('measurement_delay_s', 0.0,
              'How much earlier than the newest setpoint the measurement was taken; the PI '
              'compares it with the setpoint of its own instant. 0 in lockstep, where both '
              f'are of one instant; at most {MAX_MEASUREMENT_DELAY:g} samples [s]',
              low=0.0),
    initial_voltage_spec(),
    ParamSpec('sensor_timeout_s', 0.01,
              'Real time: age beyond which a measurement or feedforward voltage is stale '
              '[s], > 0',
              low=0.0),
    ParamSpec('error_after_s', 1.0,
              'Diagnostics: a drive at a voltage limit, or an input the mode needs stale, '
              'without a break for longer than this is an ERROR (a WARN before); 0 = never '
              '[s]', low=0.0),
    ParamSpec('measurement_qos', 'reliable',
              'Reliability of the measured_displacement subscription; best_effort connects '
              'to sensor-data publishers (real time only) [-]',
              read_only=True, choices=RELIABILITY_CHOICES),
    *loop_specs(),
)
"""Parameters of the node, SI units."""

TOPICS = (
    loop_topic('subscribes', 'displacement_setpoint'),
    loop_topic('subscribes', 'feedforward_voltage', 'feedforward and hybrid modes'),
    loop_topic('subscribes', 'measured_displacement',
               'pi and hybrid modes; reliability from measurement_qos'),
    loop_topic('publishes', 'drive_voltage', 'always within [v_min, v_max]'),
    TopicSpec('serves', '~/reset', 'std_srvs/srv/Trigger',
              'Clear the integral without a jump, over reset_time_constant_s [-]'),
    FOLLOWED_CLOCK,
    DIAGNOSTICS,
)
"""Topics and services of the node, for its help text."""

_SETPOINT, _FEEDFORWARD, _MEASUREMENT = range(3)
_PI_MODES = ('pi', 'hybrid')
_FEEDFORWARD_MODES = ('feedforward', 'hybrid')
# Conditions of the real-time inputs, as bits of one status value.
_NO_SETPOINT, _STALE_FEEDFORWARD, _STALE_MEASUREMENT = 1, 2, 4
_STALE = _STALE_FEEDFORWARD | _STALE_MEASUREMENT
_CONDITIONS = (
    (_NO_SETPOINT, 'no setpoint: holding the drive voltage'),
    (_STALE_FEEDFORWARD, 'feedforward stale: using the linear voltage (y_d - y0) / k_v'),
    (_STALE_MEASUREMENT, 'measurement stale: integral frozen, no proportional term'),
)


def _measurement_delay(values):
    delay = values['measurement_delay_s'] * values['sample_rate_hz']
    if delay > MAX_MEASUREMENT_DELAY:
        raise ValueError(f'measurement_delay_s is {delay:g} samples at sample_rate_hz, more '
                         f'than {MAX_MEASUREMENT_DELAY:g}')
    return delay


def _build(values):
    check_voltage_limits(values)
    subscription_qos(values['time_mode'], values['measurement_qos'])
    for name in ('sensor_timeout_s', 'reset_time_constant_s'):
        if values[name] <= 0.0:
            raise ValueError(f'{name} must be > 0 s, got {values[name]!r}')
    pi = PIParams(p=values['p'], i=values['i'], i_clamp_min=values['i_clamp_min'],
                  i_clamp_max=values['i_clamp_max'], u_clamp_min=values['v_min'],
                  u_clamp_max=values['v_max'],
                  antiwindup_strategy=values['antiwindup_strategy'],
                  tracking_time_constant=values['tracking_time_constant'],
                  dt=1.0 / values['sample_rate_hz'])
    return HybridControlLaw(values['mode'], values['k_v'], pi, values['v_min'], values['v_max'],
                            values['y0'], max_slew_rate=values['max_slew_rate'],
                            measurement_delay=_measurement_delay(values))


class HybridController(ParameterNode):
    """The drive-voltage controller of the loop."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, check_initial_voltage, **kwargs)
        self._law = None
        self._bleed = IntegralBleed()
        # A drive voltage to take over at the next computed sample, or None.
        self._hold = None
        self._sampling = None
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._start()

    def _start(self):
        values = self._node_parameters.values
        self._set_up(self.create_publisher)
        self._rest(values['initial_voltage'])
        if not self._lockstep:
            self._start_sampling()
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)

    def _set_up(self, create_publisher):
        """Build the law, the input checks and the topics from the loaded parameters."""
        values = self._node_parameters.values
        schedule_node(self, values)
        self._law = self._node_parameters.candidate
        self._last_feedforward = math.nan
        logger = self.get_logger()
        self._input_guards = (
            InputGuard('displacement_setpoint', logger, out_of_range='pass'),
            InputGuard('feedforward_voltage', logger, out_of_range='clamp'),
            InputGuard('measured_displacement', logger))
        self._samples = 0
        self._saturated = 0
        self._saturated_run = 0
        self._stale_episodes = 0
        self._status = 0
        self._stale_since_ns = None
        self._stale_for_ns = 0
        self._configure(values)
        self._output = Float64()
        time_mode = values['time_mode']
        self._publisher = self._create_loop_output('drive_voltage', create_publisher)
        loop_qos = subscription_qos(time_mode)
        topics = (('displacement_setpoint', loop_qos), ('feedforward_voltage', loop_qos),
                  ('measured_displacement',
                   subscription_qos(time_mode, values['measurement_qos'])))
        self._lockstep = time_mode == 'lockstep'
        if self._lockstep:
            self._queues = (deque(), deque(), deque())
            self._owed = [0, 0, 0]
            callback = self._on_lockstep
        else:
            self._latest = [math.nan, math.nan, math.nan]
            self._received_ns = [None, None, None]
            callback = self._on_realtime
        self._subscriptions_of_loop = [
            self.create_subscription(Float64, topic, partial(callback, index), qos)
            for index, (topic, qos) in enumerate(topics)]

    def _start_sampling(self):
        self._sampling = SampleLoop(self, self._node_parameters.values['sample_rate_hz'],
                                    self._on_sample)

    def _rest(self, voltage):
        """Put the law at rest at a drive voltage, as build_loop does."""
        values = self._node_parameters.values
        # The rest state of build_loop: drive, setpoint history and, in pure
        # PI, an integral that carries the whole drive.
        self._law.reset(voltage=voltage, setpoint=values['k_v'] * voltage + values['y0'])
        if self._law.mode == 'pi':
            self._law.pi.reset(integral=voltage)
        self._bleed.remaining = 0.0

    def _on_reset(self, request, response):
        law = self._law
        if law is None:
            response.success, response.message = False, 'not configured: no integral'
        elif law.mode not in _PI_MODES:
            response.success = False
            response.message = f'mode {law.mode} has no integral to clear'
        else:
            values = self._node_parameters.values
            cleared = self._bleed.start(law.pi, values['reset_time_constant_s'],
                                        1.0 / values['sample_rate_hz'])
            response.success = True
            response.message = (f'clearing an integral of {cleared:.6g} V with a time constant '
                                f'of {values["reset_time_constant_s"]:g} s')
            self.get_logger().info(response.message)
        return response

    def _configure(self, values):
        mode = values['mode']
        self._needs_feedforward = mode in _FEEDFORWARD_MODES
        self._needs_measurement = mode in _PI_MODES
        self._timeout_ns = round(values['sensor_timeout_s'] * 1e9)
        k_v, y0, v_min, v_max = values['k_v'], values['y0'], values['v_min'], values['v_max']
        self._linear = (k_v, y0)
        self._limits = (v_min, v_max)
        self._input_guards[_SETPOINT].set_range(y0 + k_v * v_min, y0 + k_v * v_max)
        self._input_guards[_FEEDFORWARD].set_range(v_min, v_max)

    def _apply(self, candidate, changed):
        law = self._law
        previous_mode = law.mode
        law.pi.set_params(candidate.pi.params)
        law.coeffs = candidate.coeffs
        law.mode = candidate.mode
        # The limits come before the slew limit: the last output (state[0],
        # where the slew window is centred) moves into new limits at once.
        values = self._node_parameters.values
        law.state[0] = min(max(law.voltage, values['v_min']), values['v_max'])
        if law.mode != previous_mode and law.mode in _PI_MODES:
            feedforward = self._last_feedforward if law.mode == 'hybrid' else 0.0
            law.pi.reset(integral=law.voltage - (feedforward if math.isfinite(feedforward)
                                                 else 0.0))
            self._bleed.remaining = 0.0
        self._configure(values)
        if self._lockstep:
            # A mode that needs fewer inputs may complete queued samples.
            self._lockstep_step()

    def _publish(self, voltage):
        self._samples += 1
        v_min, v_max = self._limits
        if not v_min < voltage < v_max:
            self._saturated += 1
            self._saturated_run += 1
        else:
            self._saturated_run = 0
        self._output.data = voltage
        self._publisher.publish(self._output)

    def _on_lockstep(self, index, msg):
        guard = self._input_guards[index]
        value = guard.check(msg.data)
        if index == _MEASUREMENT and guard.in_burst:
            value = math.nan  # marks the measurement of this sample invalid
        if index == _FEEDFORWARD:
            # Also when dropped: the best guess of the coming one, for a
            # bumpless switch into hybrid.
            self._last_feedforward = value
        if self._owed[index]:
            self._owed[index] -= 1
            return
        self._queues[index].append(value)
        self._lockstep_step()

    def _take(self, index):
        queue = self._queues[index]
        if queue:
            return queue.popleft()
        # Not needed now: its message for this sample is dropped on arrival.
        self._owed[index] += 1
        return math.nan

    def _lockstep_step(self):
        setpoints, feedforwards, measurements = self._queues
        while (setpoints and (feedforwards or not self._needs_feedforward)
               and (measurements or not self._needs_measurement)):
            y_d = setpoints.popleft()
            v_ff = self._take(_FEEDFORWARD)
            y_m = self._take(_MEASUREMENT)
            self._publish(self._step_law(y_d, v_ff, y_m, True))

    def _step_law(self, y_d, v_ff, y_m, valid):
        law = self._law
        usable = math.isfinite(y_d) and (law.mode != 'hybrid' or math.isfinite(v_ff))
        if self._hold is not None and usable:
            self._take_over(self._hold, y_d, v_ff, y_m, valid and math.isfinite(y_m))
            self._hold = None
        self._bleed.apply(law.pi)
        return law.step(y_d, v_ff, y_m, valid)

    def _take_over(self, voltage, y_d, v_ff, y_m, valid):
        """Start the law from a held drive: its output for these inputs is ``voltage``."""
        law = self._law
        law.reset(voltage=voltage, setpoint=y_d)
        self._bleed.remaining = 0.0
        if law.mode in _PI_MODES:
            values = self._node_parameters.values
            error = (y_d - y_m) / values['k_v'] if valid else 0.0
            law.pi.reset(integral=holding_integral(
                voltage, v_ff if law.mode == 'hybrid' else 0.0, values['p'], error))

    def _on_realtime(self, index, msg):
        guard = self._input_guards[index]
        value = guard.check(msg.data)
        if guard.in_burst:
            return  # not fresh: the last good value goes stale in time
        self._latest[index] = value
        self._received_ns[index] = time.monotonic_ns()

    def _fresh(self, index, now_ns):
        received = self._received_ns[index]
        return received is not None and now_ns - received <= self._timeout_ns

    def _on_sample(self, index, now_ns):
        self._realtime_step(now_ns)

    def _realtime_step(self, now_ns):
        law = self._law
        if self._received_ns[_SETPOINT] is None:
            status = _NO_SETPOINT
            voltage = law.voltage
        else:
            status = 0
            y_d, v_ff, y_m = self._latest
            if not self._fresh(_FEEDFORWARD, now_ns):
                k_v, y0 = self._linear
                v_ff = (y_d - y0) / k_v
                status |= _STALE_FEEDFORWARD if self._needs_feedforward else 0
            valid = self._fresh(_MEASUREMENT, now_ns)
            if not valid:
                status |= _STALE_MEASUREMENT if self._needs_measurement else 0
            self._last_feedforward = v_ff
            voltage = self._step_law(y_d, v_ff, y_m, valid)
        if status != self._status:
            self._report(status, now_ns)
        if self._stale_since_ns is not None:
            self._stale_for_ns = now_ns - self._stale_since_ns
        self._publish(voltage)

    def _report(self, status, now_ns):
        if status & _STALE_MEASUREMENT and not self._status & _STALE_MEASUREMENT:
            self._stale_episodes += 1
        if not status & _STALE:
            self._stale_since_ns, self._stale_for_ns = None, 0
        elif self._stale_since_ns is None:
            self._stale_since_ns = now_ns
        self._status = status
        if status:
            self.get_logger().warning('; '.join(
                text for bit, text in _CONDITIONS if status & bit))
        else:
            self.get_logger().info('all inputs fresh')

    def _health(self):
        values = {'mode': self._law.mode,
                  'time_mode': 'lockstep' if self._lockstep else 'realtime',
                  'integral': self._law.pi.integral}
        for guard in self._input_guards:
            values.update(guard.items())
        values.update({'samples': self._samples, 'saturated samples': self._saturated,
                       'saturated fraction': self._saturated / max(self._samples, 1),
                       'stale inputs': '; '.join(
                           text for bit, text in _CONDITIONS if self._status & bit) or 'none',
                       'stale measurement episodes': self._stale_episodes})
        if self._sampling is not None:
            values.update(self._sampling.grid.items())
        # Saturation in samples, so that lockstep counts simulated time.
        saturated_s = self._saturated_run / self._node_parameters.values['sample_rate_hz']
        stale_s = self._stale_for_ns * 1e-9
        values.update({'saturated for [s]': saturated_s, 'stale for [s]': stale_s})
        problems = [text for bit, text in _CONDITIONS if self._status & bit]
        problems += [f'rejecting {guard.name}' for guard in self._input_guards
                     if guard.in_burst]
        limit = self._node_parameters.values['error_after_s']
        lasting = [f'{what} for {seconds:.3g} s' for what, seconds in (
            ('drive at a voltage limit', saturated_s), ('inputs stale', stale_s))
            if limit > 0.0 and seconds > limit]
        if lasting:
            return ERROR, '; '.join(lasting + problems), values
        if problems:
            return WARN, '; '.join(problems), values
        return OK, 'running', values


main = node_main(HybridController, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
