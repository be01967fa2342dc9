"""
Isolation controller node: the example platform's outer vibration loop.

It stands for a platform's vibration controller, the loop above hvi_ros: every leg's
``displacement_setpoint`` is its rest setpoint plus the command of
:class:`hvi_ros.core.isolation.IsolationLaw`, the measured floor predicted across
``latency_s`` and cancelled. docs/nodes.md lists its parameters and topics.
"""

import sys

from hvi_ros.core.isolation import IsolationLaw
from hvi_ros.core.prediction import MAX_PREDICTION_HORIZON, MAX_PREDICTION_ORDER
from hvi_ros.nodes.payload_simulator import EXAMPLE_LEGS
from hvi_ros.ros.parameters import loop_specs, ParamSpec, REALTIME_ONLY
from hvi_ros.ros.stage import In, Out, Stage, stage_main

__all__ = ['ISOLATION_MODES', 'IsolationController', 'main']

ISOLATION_MODES = ('active', 'passive')
"""``active``: cancel the floor; ``passive``: hold the legs at rest."""

_EXAMPLE_REST_M = 20e-6

_PARAMETERS = (
    ParamSpec('mode', 'active', 'active: cancel the floor with the legs; passive: hold them at '
              'rest [-]', choices=ISOLATION_MODES),
    ParamSpec('legs', EXAMPLE_LEGS, 'Namespaces of the legs whose displacement_setpoint is '
              'commanded [-]', read_only=True),
    ParamSpec('leg_rest_setpoints_m', (_EXAMPLE_REST_M,) * len(EXAMPLE_LEGS),
              "Each leg's setpoint at rest, one per leg [m]"),
    ParamSpec('latency_s', 0.0, "Latency from a command to the legs' motion, across which the "
              f'floor is predicted; at most {MAX_PREDICTION_HORIZON:g} samples [s]', low=0.0),
    ParamSpec('prediction_order', 2, 'Degree of the polynomial that predicts the floor [-]',
              low=0, high=MAX_PREDICTION_ORDER),
    ParamSpec('max_command_m', 5e-6, 'Largest command about the rest setpoints [m], > 0',
              low=0.0),
    ParamSpec('floor_timeout_s', 0.1, 'Age beyond which the floor measurement is stale and the '
              'legs are held at rest [s], > 0', low=0.0),
    *loop_specs(REALTIME_ONLY, follow_clock=False),
)


def _build(values):
    if len(values['leg_rest_setpoints_m']) != len(values['legs']):
        raise ValueError(f'leg_rest_setpoints_m needs one entry per leg ({len(values["legs"])}),'
                         f' got {len(values["leg_rest_setpoints_m"])}')
    if not all(leg.startswith('/') for leg in values['legs']):
        raise ValueError(f'legs must list absolute namespaces, got {values["legs"]!r}')
    if values['floor_timeout_s'] <= 0.0:
        raise ValueError(f'floor_timeout_s must be > 0 s, got {values["floor_timeout_s"]!r}')
    return IsolationLaw(values['latency_s'] * values['sample_rate_hz'],
                        values['prediction_order'], values['max_command_m'])


class IsolationController(Stage):
    """The outer loop that commands every leg's setpoint."""

    name = 'isolation_controller'
    params = _PARAMETERS
    inputs = (In('floor_displacement', 'the latest value', out_of_range='reject',
                 stale_text='no fresh floor measurement: legs held at rest'),)
    outputs = (Out('<leg>/displacement_setpoint',
                   "each leg's: its rest setpoint plus the isolation command"),)
    timeout_param = 'floor_timeout_s'

    def __init__(self, **kwargs):
        self._command = 0.0
        self._holding = True
        super().__init__(**kwargs)

    def stage_outputs(self, values):
        return tuple(Out(f'{leg}/displacement_setpoint') for leg in values['legs'])

    @staticmethod
    def configure(values):
        return _build(values)

    def carry(self, old, new, changed):
        # A change of the law restarts the prediction from the next floor sample.
        return new if changed & {'mode', 'latency_s', 'prediction_order', 'max_command_m'} else old

    def update(self, law, x):
        fresh = x.fresh['floor_displacement']
        if fresh == self._holding:
            self._holding = not fresh
            law.reset()
        active = fresh and self.values['mode'] == 'active'
        self._command = law.step(x['floor_displacement']) if active else 0.0
        return tuple(rest + self._command for rest in self.values['leg_rest_setpoints_m'])

    def health_items(self, law):
        values = self.values
        return [], {'mode': values['mode'], 'latency_s': values['latency_s'],
                    'command [m]': self._command}


main = stage_main(IsolationController)


if __name__ == '__main__':
    sys.exit(main())
