"""
Hybrid controller node: feedforward plus PI, eqs. (20)-(21), on the stage runtime.

Publishes ``drive_voltage`` from :class:`hvi_ros.core.controller.HybridControlLaw`, and
its terms on ``~/controller_state``; docs/nodes.md lists its parameters and topics,
docs/safety.md what it does with bad or stale inputs, docs/ros.md the state's layout.
"""

from functools import lru_cache
import math
import sys

from hvi_ros.core.bumpless import holding_integral, IntegralBleed
from hvi_ros.core.controller import CONTROL_MODES, HybridControlLaw, MAX_MEASUREMENT_DELAY
from hvi_ros.core.gain_rule import estimated_loop_delay, integral_gain_for_delay, loop_margins
from hvi_ros.core.pi import ANTIWINDUP_STRATEGIES, PIParams
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT, DEFAULT_PI
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_voltage_limits, initial_voltage_spec,
    loop_specs, ParamSpec, SAMPLE_RATE_HZ, voltage_limit_specs,
)
from hvi_ros.ros.qos import RELIABILITY_CHOICES, subscription_qos
from hvi_ros.ros.stage import DRIVE_SPECS, In, Out, Stage, stage_main
from hvi_ros.ros.usage import TopicSpec
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger

__all__ = ['CONTROLLER_STATE_FIELDS', 'HybridController', 'main']

CONTROLLER_STATE_FIELDS = ('setpoint', 'measurement', 'error', 'p_term', 'i_term',
                           'feedforward', 'output')
"""The entries of a ``~/controller_state`` message, in order (its layout's label)."""

PI_MODES = ('pi', 'hybrid')
THIN_MARGINS = (30.0, 1.5)
"""Phase [deg] and gain margins below which the diagnostics WARN."""
FEEDFORWARD_MODES = ('feedforward', 'hybrid')


def _measurement_delay(values):
    delay = values['measurement_delay_s'] * values['sample_rate_hz']
    if delay > MAX_MEASUREMENT_DELAY:
        raise ValueError(f'measurement_delay_s is {delay:g} samples at sample_rate_hz, more '
                         f'than {MAX_MEASUREMENT_DELAY:g}')
    return delay


def _delay_default(values):
    return estimated_loop_delay(values['time_mode'], values['sample_rate_hz'])


def _integral_default(values):
    return integral_gain_for_delay(values['loop_delay_s'], 1.0 / values['sample_rate_hz'])


# The margins take 1.5 ms of numpy: once per set of gains, not at every /diagnostics report,
# which runs on the executor of the samples.
_margins = lru_cache(maxsize=16)(loop_margins)


def _check_margins(values):
    """Return the loop's margins; refuse an integral gain that makes it oscillate."""
    margins = _margins(values['p'], values['i'], values['loop_delay_s'],
                       1.0 / values['sample_rate_hz'])
    # Below p = 1 an oscillation comes from the integral, slow enough for the plant to be the
    # unit gain the rule assumes; above, the plant's own roll-off decides: only a warning.
    if values['mode'] in PI_MODES and not margins[1] > 1.0 and values['p'] < 1.0:
        p, i, delay = values['p'], values['i'], values['loop_delay_s']
        raise ValueError(
            f'p {p:g} and i {i:g} 1/s oscillate at a loop delay of {delay * 1e3:.3g} ms (gain '
            f'margin {margins[1]:.2f}); the integral gain of the delay rule is '
            f'{_integral_default(values):.4g} 1/s')
    return margins


def _linear_reach(values):
    k_v, y0 = values['k_v'], values['y0']
    return y0 + k_v * values['v_min'], y0 + k_v * values['v_max']


class HybridController(Stage):
    """The drive-voltage controller of the loop."""

    name = 'hybrid_controller'
    params = (
        ParamSpec('mode', 'hybrid', 'Control law [-]', choices=CONTROL_MODES),
        ParamSpec('p', DEFAULT_PI.p, 'Proportional gain on the error in volts, eq. (21) [-]',
                  low=0.0),
        ParamSpec('i', DEFAULT_PI.i, 'Integral gain; default from loop_delay_s by the delay '
                  'rule of docs/safety.md, which keeps the margins of the tuned lockstep loop '
                  '[1/s]', low=0.0,
                  derive=(_integral_default, ('loop_delay_s', 'sample_rate_hz'))),
        ParamSpec('loop_delay_s', estimated_loop_delay('lockstep', SAMPLE_RATE_HZ),
                  'Delay from a drive to the receipt of its measured response, which the PI '
                  "gains are checked against; default: the timing's estimate (docs/safety.md), "
                  'a real-time delay run measures it [s]', low=0.0, read_only=True,
                  derive=(_delay_default, ('time_mode', 'sample_rate_hz'))),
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
        ParamSpec('max_slew_rate', 1.0e6, 'Largest rate of change of the drive, an '
                  "amplifier's (1 A into a 1 uF stack); 0 = no limit [V/s]", low=0.0),
        ParamSpec('reset_time_constant_s', 0.01,
                  'Time constant with which ~/reset removes the integral [s], > 0', low=0.0),
        ParamSpec('measurement_delay_s', 0.0,
                  'How much earlier than the newest setpoint the measurement was taken; the PI '
                  'compares it with the setpoint of its own instant. 0 in lockstep, where both '
                  f'are of one instant; at most {MAX_MEASUREMENT_DELAY:g} samples [s]',
                  low=0.0),
        initial_voltage_spec(),
        ParamSpec('sensor_timeout_s', 0.01,
                  'Real time: floor of the staleness timeout of a measurement or feedforward '
                  'voltage, which is 4 of its recent longest arrival intervals up to '
                  'sensor_timeout_max_s (docs/safety.md) [s], > 0', low=0.0),
        ParamSpec('sensor_timeout_max_s', 0.1,
                  'Real time: cap of the staleness timeout, however slowly an input arrives '
                  '[s], > 0', low=0.0),
        ParamSpec('controller_state_decimation', 100,
                  'Publish ~/controller_state every this many computed samples; 1 = each, '
                  '0 = never [samples]', low=0),
        ParamSpec('error_after_s', 1.0,
                  'Diagnostics: a drive at a voltage limit, or an input the mode needs stale, '
                  'without a break for longer than this is an ERROR (a WARN before); 0 = never '
                  '[s]', low=0.0),
        ParamSpec('measurement_qos', 'reliable',
                  'Reliability of the measured_displacement subscription; best_effort connects '
                  'to sensor-data publishers (real time only) [-]',
                  read_only=True, choices=RELIABILITY_CHOICES),
        *DRIVE_SPECS,
        *loop_specs(),
    )
    inputs = (
        In('displacement_setpoint', limits=_linear_reach,
           missing_text='no setpoint: holding the drive voltage'),
        In('feedforward_voltage', 'feedforward and hybrid modes',
           needed=lambda values: values['mode'] in FEEDFORWARD_MODES, out_of_range='clamp',
           limits=lambda values: (values['v_min'], values['v_max']),
           stale_text='feedforward stale: using the linear voltage (y_d - y0) / k_v'),
        In('measured_displacement', 'pi and hybrid modes; reliability from measurement_qos; '
           'the trigger of triggered timing',
           needed=lambda values: values['mode'] in PI_MODES, trigger=True, on_bad='invalid',
           out_of_range='reject', qos_param='measurement_qos',
           stale_text='measurement stale: integral frozen, no proportional term',
           episodes_key='stale measurement episodes'),
    )
    outputs = (Out('drive_voltage', 'always within [v_min, v_max]', drive=True),)
    extra_interfaces = (
        TopicSpec('publishes', '~/controller_state', 'std_msgs/msg/Float64MultiArray',
                  'The law of a sample every controller_state_decimation: '
                  + ', '.join(CONTROLLER_STATE_FIELDS) + ' [m, m, V, V, V, V, V]'),
        TopicSpec('serves', '~/reset', 'std_srvs/srv/Trigger',
                  'Release a latched loop fault (the loop resumes from the held drive); else '
                  'clear the integral without a jump, over reset_time_constant_s [-]'),)
    timeout_param = 'sensor_timeout_s'
    timeout_cap_param = 'sensor_timeout_max_s'

    def __init__(self, **kwargs):
        self._bleed = IntegralBleed()
        self._hold = None  # a drive to take over at the next computed sample
        self._computed = 0
        self._state = Float64MultiArray()
        self._state.layout.dim = [MultiArrayDimension(
            label=','.join(CONTROLLER_STATE_FIELDS), size=len(CONTROLLER_STATE_FIELDS),
            stride=len(CONTROLLER_STATE_FIELDS))]
        super().__init__(**kwargs)
        # An observer's topic (docs/ros.md): reliable, volatile, keep last 10.
        self._state_publisher = self.create_publisher(
            Float64MultiArray, '~/controller_state', QoSProfile(depth=10))
        self.create_service(Trigger, '~/reset', self._on_reset)

    @staticmethod
    def configure(values):
        check_voltage_limits(values)
        _check_margins(values)
        subscription_qos(values['time_mode'], values['measurement_qos'])
        for name in ('sensor_timeout_s', 'sensor_timeout_max_s', 'reset_time_constant_s'):
            if values[name] <= 0.0:
                raise ValueError(f'{name} must be > 0 s, got {values[name]!r}')
        pi = PIParams(p=values['p'], i=values['i'], i_clamp_min=values['i_clamp_min'],
                      i_clamp_max=values['i_clamp_max'], u_clamp_min=values['v_min'],
                      u_clamp_max=values['v_max'],
                      antiwindup_strategy=values['antiwindup_strategy'],
                      tracking_time_constant=values['tracking_time_constant'],
                      dt=1.0 / values['sample_rate_hz'])
        return HybridControlLaw(values['mode'], values['k_v'], pi, values['v_min'],
                                values['v_max'], values['y0'],
                                max_slew_rate=values['max_slew_rate'],
                                measurement_delay=_measurement_delay(values))

    def rest(self, law, voltage):
        """Put the law at rest at a drive voltage, as the offline loop starts."""
        values = self.values
        law.reset(voltage=voltage, setpoint=values['k_v'] * voltage + values['y0'])
        if law.mode == 'pi':
            law.pi.reset(integral=voltage)  # pure PI: the integral carries the whole drive
        self._bleed.remaining = 0.0

    def activate(self, law, held):
        self._hold = held

    def carry(self, old, new, changed):
        new.carry_state_from(old)
        # The limits first: the slew window is centred on the last output.
        new.voltage = min(max(old.voltage, self.values['v_min']), self.values['v_max'])
        if new.mode != old.mode and new.mode in PI_MODES:
            feedforward = self.latest['feedforward_voltage'] if new.mode == 'hybrid' else 0.0
            new.pi.reset(integral=new.voltage - (feedforward if math.isfinite(feedforward)
                                                 else 0.0))
            self._bleed.remaining = 0.0
        return new

    def update(self, law, x):
        y_d = x['displacement_setpoint']
        if not x.received['displacement_setpoint']:
            return law.voltage  # no setpoint yet: hold the drive
        v_ff, y_m = x['feedforward_voltage'], x['measured_displacement']
        if not x.fresh['feedforward_voltage'] and not self._lockstep:
            v_ff = (y_d - self.values['y0']) / self.values['k_v']
        valid = x.fresh['measured_displacement']
        usable = math.isfinite(y_d) and (law.mode != 'hybrid' or math.isfinite(v_ff))
        if self._hold is not None and usable:
            self._take_over(law, self._hold, y_d, v_ff, y_m, valid and math.isfinite(y_m))
            self._hold = None
        self._bleed.apply(law.pi)
        integral = law.pi.integral
        drive = law.step(y_d, v_ff, y_m, valid or self._lockstep)
        decimation = self.values['controller_state_decimation']
        self._computed += 1
        if decimation and self._computed % decimation == 0:
            self._publish_state(law, y_d, y_m if valid or self._lockstep else math.nan, v_ff,
                                integral, drive)
        return drive

    def _publish_state(self, law, y_d, y_m, v_ff, integral, drive):
        """Publish the terms of the drive just computed, as CONTROLLER_STATE_FIELDS."""
        error, p_term, i_term = math.nan, 0.0, 0.0
        if law.mode in PI_MODES:
            error = law.pi.error if math.isfinite(y_m) else math.nan
            p_term, i_term = law.pi.params.p * law.pi.error, integral
        feedforward = {'open_loop': (y_d - self.values['y0']) / self.values['k_v'],
                       'pi': 0.0}.get(law.mode, v_ff)
        self._state.data = [float(y_d), float(y_m), error, p_term, i_term, float(feedforward),
                            float(drive)]
        self._state_publisher.publish(self._state)

    def loop_error(self, law, x):
        """Return the error the PI acts on, in volts; NaN without PI or a valid measurement."""
        if law.mode not in PI_MODES or not x.fresh['measured_displacement']:
            return math.nan
        return (x['displacement_setpoint'] - x['measured_displacement']) / self.values['k_v']

    def open_loop(self, law, x):
        """Return the feedforward voltage, or the linear one where none is fresh."""
        if law.mode in FEEDFORWARD_MODES and x.fresh['feedforward_voltage']:
            return x['feedforward_voltage']
        return (x['displacement_setpoint'] - self.values['y0']) / self.values['k_v']

    def _take_over(self, law, voltage, y_d, v_ff, y_m, valid):
        """Start the law from a held drive: its output for these inputs is ``voltage``."""
        law.reset(voltage=voltage, setpoint=y_d)
        self._bleed.remaining = 0.0
        if law.mode in PI_MODES:
            values = self.values
            error = (y_d - y_m) / values['k_v'] if valid else 0.0
            law.pi.reset(integral=holding_integral(
                voltage, v_ff if law.mode == 'hybrid' else 0.0, values['p'], error))

    def _on_reset(self, request, response):
        law = self.core
        if self.clear_fault():
            response.success = True
            response.message = f'loop fault released: resuming from {self._held:.6g} V'
        elif self.lifecycle_state != 'active':
            response.success = False
            response.message = f'{self.lifecycle_state}: activation starts the integral afresh'
        elif law.mode not in PI_MODES:
            response.success = False
            response.message = f'mode {law.mode} has no integral to clear'
        else:
            values = self.values
            cleared = self._bleed.start(law.pi, values['reset_time_constant_s'],
                                        1.0 / values['sample_rate_hz'])
            response.success = True
            response.message = (f'clearing an integral of {cleared:.6g} V with a time constant '
                                f'of {values["reset_time_constant_s"]:g} s')
            self.get_logger().info(response.message)
        return response

    def health_items(self, law):
        problems, items = [], {'mode': law.mode, 'integral': law.pi.integral}
        if law.mode in PI_MODES:
            phase, gain = _check_margins(self.values)
            items.update({'phase margin [deg]': phase, 'gain margin': gain})
            if phase < THIN_MARGINS[0] or gain < THIN_MARGINS[1]:
                problems.append(f'thin stability margins at loop_delay_s: {phase:.3g} deg, '
                                f'gain margin {gain:.3g}')
        return problems, items


main = stage_main(HybridController)


if __name__ == '__main__':
    sys.exit(main())
