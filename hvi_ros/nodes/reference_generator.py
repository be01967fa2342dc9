"""
Reference generator node: the displacement setpoint of the loop.

A signal of :mod:`hvi_ros.core.references` chosen by ``kind``; the default is the paper's
test, the linear image of its 60 Hz, 90 V drive through the calibrated plant. With
``publish_preview`` it also publishes the setpoint at the preview horizon. docs/nodes.md
lists its parameters and topics.
"""

import math
import sys

from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, PAPER_TEST, paper_test_frequency
from hvi_ros.core.references import CHIRP_METHODS, make_reference
from hvi_ros.ros.parameters import horizon_samples, horizon_specs, loop_specs, ParamSpec
from hvi_ros.ros.stage import In, Out, Stage, stage_main
from hvi_ros.ros.timing import clock_seconds, CLOCK_TOPIC
from rosgraph_msgs.msg import Clock

__all__ = ['ReferenceGenerator', 'main', 'reference_from_values']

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

_PARAMETERS = (
    ParamSpec('kind', 'sine', 'Signal kind [-]', choices=tuple(_ARGUMENTS)),
    ParamSpec('amplitude_m', _AMPLITUDE, 'Peak amplitude: sine, triangle, chirp [m]', low=0.0),
    ParamSpec('offset_m', _OFFSET, 'Mean value: sine, triangle, chirp, multisine [m]'),
    ParamSpec('frequency_hz', PAPER_TEST['frequency_hz'],
              "Frequency: sine, triangle; default: the paper's 60 Hz at 10 kHz, scaled to "
              'sample_rate_hz (its samples per cycle) [Hz]', low=0.0,
              derive=(lambda values: paper_test_frequency(values['sample_rate_hz']),
                      ('sample_rate_hz',))),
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


class ReferenceGenerator(Stage):
    """The setpoint source of the loop."""

    name = 'reference_generator'
    params = _PARAMETERS
    inputs = (In(CLOCK_TOPIC, 'Lockstep: one setpoint per clock message, at its time [s]',
                 msg=Clock, read=lambda msg: clock_seconds(msg.clock), timings=('lockstep',)),)
    outputs = (
        Out('displacement_setpoint_preview', 'with publish_preview; before the setpoint',
            exists=lambda values: values['publish_preview']),
        Out('displacement_setpoint', 'the reference signal'),
    )

    @staticmethod
    def configure(values):
        return reference_from_values(values), horizon_samples(values, 'preview')

    def carry(self, old, new, changed):
        return new  # a signal of time: nothing to carry

    def update(self, core, x):
        reference, preview_samples = core
        period = 1.0 / self.values['sample_rate_hz']
        t = x[CLOCK_TOPIC] if self._lockstep else x.index * self._sampling.grid.period_ns * 1e-9
        if self.values['publish_preview']:
            return reference(t + preview_samples * period), reference(t)
        return reference(t)

    def health_items(self, core):
        return [], {'kind': self.values['kind']}


main = stage_main(ReferenceGenerator)


if __name__ == '__main__':
    sys.exit(main())
