"""
Reference generator node: the displacement setpoint of the loop.

Publishes ``displacement_setpoint`` [m] (std_msgs/Float64) from a signal of
:mod:`hvi_ros.core.references`, chosen by ``kind``:

* ``sine``: ``offset_m + amplitude_m sin(2 pi frequency_hz t + phase_rad)``;
* ``triangle``: ``amplitude_m``, ``offset_m``, ``frequency_hz``;
* ``steps``: ``step_levels_m`` held ``step_duration_s`` each, cyclically;
* ``chirp``: ``amplitude_m``, ``offset_m``, from ``chirp_f0_hz`` to
  ``chirp_f1_hz`` over ``chirp_duration_s`` (``chirp_method``);
* ``multisine``: ``offset_m`` plus components ``multisine_amplitudes_m`` at
  ``multisine_frequencies_hz``, with Schroeder phases.

The default is the paper's test, the linear image of its 60 Hz, 90 V drive
through the calibrated plant:
``k_v (60 V - 45 V cos(2 pi 60 t)) + y0``
(:func:`hvi_ros.core.presets.paper_test_setpoint`), written as a sine with
``phase_rad = -pi/2``.

Lockstep: one setpoint per ``/clock`` message, at that message's time.

Real time: one setpoint per deadline of the sample clock
(:mod:`hvi_ros.ros.sample_loop`) at ``sample_rate_hz``, at ``t_k = k /
sample_rate_hz`` for sample ``k``: the signal keeps its phase however late a
sample runs. The message of sample ``k`` is the setpoint of that sample's
instant ``t_k``.

Preview: the generator knows its trajectory, so with ``publish_preview``
true it also publishes ``displacement_setpoint_preview``, the setpoint
``r(t_k + h)`` at the horizon ``h`` of ``preview_samples`` (lockstep) or
``preview_horizon_s`` (real time) after each sample's instant, for a
feedforward compensator with ``preview`` true to invert instead of
predicting. An upstream controller that computes its setpoint sample by
sample cannot do this; prediction is the default.

Every parameter except the time settings and ``publish_preview`` can
change while the node runs; the new signal applies from the next sample.

Its health report on ``/diagnostics`` gives the signal kind, the samples
published and, in real time, the missed deadlines and late samples.
"""

import math
import sys

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, PAPER_TEST
from hvi_ros.core.references import CHIRP_METHODS, make_reference
from hvi_ros.ros.health import DIAGNOSTICS, HealthReporter, OK
from hvi_ros.ros.parameter_node import ParameterNode
from hvi_ros.ros.parameters import (
    horizon_samples, horizon_specs, loop_specs, ParamSpec,
)
from hvi_ros.ros.qos import publisher_qos, subscription_qos
from hvi_ros.ros.sample_loop import SampleLoop
from hvi_ros.ros.scheduling import schedule_node
from hvi_ros.ros.spin import node_main
from hvi_ros.ros.timing import clock_seconds, CLOCK_TOPIC
from hvi_ros.ros.usage import loop_topic, TopicSpec
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

__all__ = ['NODE_NAME', 'PARAMETERS', 'TOPICS', 'ReferenceGenerator', 'main']

NODE_NAME = 'reference_generator'

# make_reference keyword -> parameter name, per kind.
_ARGUMENTS = {
    'sine': {'amplitude': 'amplitude_m', 'offset': 'offset_m', 'frequency_hz': 'frequency_hz',
             'phase': 'phase_rad'},
    'triangle': {'amplitude': 'amplitude_m', 'offset': 'offset_m',
                 'frequency_hz': 'frequency_hz'},
    'steps': {'levels': 'step_levels_m', 'step_duration': 'step_duration_s'},
    'chirp': {'amplitude': 'amplitude_m', 'offset': 'offset_m', 'f0_hz': 'chirp_f0_hz',
              'f1_hz': 'chirp_f1_hz', 'duration': 'chirp_duration_s', 'method': 'chirp_method'},
    'multisine': {'amplitudes': 'multisine_amplitudes_m',
                  'frequencies_hz': 'multisine_frequencies_hz', 'offset': 'offset_m'},
}

_AMPLITUDE = CALIBRATED_HYSTERESIS.k_v * PAPER_TEST['v_amplitude']
_OFFSET = CALIBRATED_HYSTERESIS.k_v * PAPER_TEST['v_mean'] + CALIBRATED_HYSTERESIS.y0

PARAMETERS = (
    ParamSpec('kind', 'sine', 'Signal kind [-]', choices=tuple(_ARGUMENTS)),
    ParamSpec('amplitude_m', _AMPLITUDE, 'Peak amplitude: sine, triangle, chirp [m]', low=0.0),
    ParamSpec('offset_m', _OFFSET, 'Mean value: sine, triangle, chirp, multisine [m]'),
    ParamSpec('frequency_hz', PAPER_TEST['frequency_hz'], 'Frequency: sine, triangle [Hz]',
              low=0.0),
    ParamSpec('phase_rad', -0.5 * math.pi, 'Phase at t = 0: sine [rad]'),
    ParamSpec('step_levels_m', (_OFFSET - _AMPLITUDE, _OFFSET, _OFFSET + _AMPLITUDE),
              'Levels held one after the other: steps [m]'),
    ParamSpec('step_duration_s', 0.01, 'Time each level is held: steps [s], > 0', low=0.0),
    ParamSpec('chirp_f0_hz', 1.0, 'Start frequency: chirp [Hz]', low=0.0),
    ParamSpec('chirp_f1_hz', 200.0, 'End frequency: chirp [Hz]', low=0.0),
    ParamSpec('chirp_duration_s', 1.0, 'Sweep time: chirp [s], > 0', low=0.0),
    ParamSpec('chirp_method', 'linear', 'Sweep law: chirp [-]', choices=CHIRP_METHODS),
    ParamSpec('multisine_amplitudes_m', (_AMPLITUDE / 3.0,) * 3,
              'Amplitude of each component: multisine [m]'),
    ParamSpec('multisine_frequencies_hz', (10.0, 60.0, 200.0),
              'Frequency of each component: multisine [Hz]'),
    ParamSpec('publish_preview', False,
              'Also publish displacement_setpoint_preview, the setpoint at the preview '
              'horizon [-]', read_only=True),
    *horizon_specs('preview', 'how far after each sample the previewed setpoint is'),
    *loop_specs(),
)
"""Parameters of the node, SI units."""

TOPICS = (
    TopicSpec('subscribes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
              'Lockstep: one setpoint per clock message, at its time [s]'),
    loop_topic('publishes', 'displacement_setpoint', 'the reference signal'),
    loop_topic('publishes', 'displacement_setpoint_preview', 'with publish_preview'),
    DIAGNOSTICS,
)
"""Topics of the node, for its help text."""


def _build(values):
    return reference_from_values(values), horizon_samples(values, 'preview')


def reference_from_values(values):
    """
    Build the reference signal that a set of parameter values describes.

    The parameters of every kind are checked, not only those of the kind in
    use, so that switching ``kind`` later cannot fail.

    Parameters
    ----------
    values : dict
        Checked parameter values of the node (see :data:`PARAMETERS`).

    Returns
    -------
    hvi_ros.core.references.Reference
        Callable ``r(t)`` [m] of the kind ``values['kind']``.

    Raises
    ------
    ValueError
        If the values do not make a valid signal of some kind.

    """
    signals = {kind: make_reference(kind, **{keyword: values[name]
                                             for keyword, name in arguments.items()})
               for kind, arguments in _ARGUMENTS.items()}
    return signals[values['kind']]


class ReferenceGenerator(ParameterNode):
    """The setpoint source of the loop."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, PARAMETERS, _build, **kwargs)
        values = self._node_parameters.values
        schedule_node(self, values)
        self._apply(self._node_parameters.candidate, ())
        self._period = 1.0 / values['sample_rate_hz']
        self._samples = 0
        self._output = Float64()
        time_mode = values['time_mode']
        self._publisher = self._create_loop_output('displacement_setpoint')
        self._preview_publisher = None
        if values['publish_preview']:
            self._preview_output = Float64()
            self._preview_publisher = self.create_publisher(
                Float64, 'displacement_setpoint_preview', publisher_qos(time_mode))
        lockstep = time_mode == 'lockstep'
        self._sampling = None
        self.health = HealthReporter(self, values['diagnostics_period_s'], self._health)
        if lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock,
                                     subscription_qos(time_mode))
        else:
            self._sampling = SampleLoop(self, values['sample_rate_hz'], self._on_sample)

    def _apply(self, candidate, changed):
        self._reference, self._preview_samples = candidate

    def _health(self):
        values = {'kind': self._node_parameters.values['kind'],
                  'time_mode': 'realtime' if self._sampling else 'lockstep',
                  'samples': self._samples}
        if self._sampling is not None:
            values.update(self._sampling.grid.items())
        return OK, 'running', values

    def _publish(self, t):
        self._samples += 1
        if self._preview_publisher is not None:
            # Before the setpoint: a compensator has it when the sample starts.
            self._preview_output.data = self._reference(
                t + self._preview_samples * self._period)
            self._preview_publisher.publish(self._preview_output)
        self._output.data = self._reference(t)
        self._publisher.publish(self._output)

    def _on_clock(self, msg):
        self._publish(clock_seconds(msg.clock))

    def _on_sample(self, index, now_ns):
        self._publish(index * self._sampling.grid.period_ns * 1e-9)


main = node_main(ReferenceGenerator, NODE_NAME, __doc__, PARAMETERS, TOPICS)


if __name__ == '__main__':
    sys.exit(main())
