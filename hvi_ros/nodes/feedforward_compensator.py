"""
Feedforward hysteresis compensator node: the inverse of the identified Bouc-Wen model.

Publishes ``feedforward_voltage`` for each setpoint, predicted across the loop's delay
(:mod:`hvi_ros.core.prediction`); ``method`` chooses the exact inverse or the paper's
observer (eq. 18). docs/nodes.md lists its parameters and topics.
"""

import math
import sys

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.bumpless import rested_hysteresis
from hvi_ros.core.feedforward import InverseFeedforward, PaperFeedforward
from hvi_ros.core.prediction import MAX_PREDICTION_ORDER
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS, CALIBRATED_PLANT
from hvi_ros.ros.parameters import (
    bouc_wen_specs, check_voltage_limits, horizon_samples, horizon_specs,
    initial_state_spec, initial_voltage_spec, loop_specs, ParamSpec, voltage_limit_specs,
)
from hvi_ros.ros.stage import DRIVE_SPECS, In, Out, Stage, stage_main

__all__ = ['FEEDFORWARD_CLASSES', 'FeedforwardCompensator', 'main']

FEEDFORWARD_CLASSES = {'inverse': InverseFeedforward, 'paper': PaperFeedforward}
"""Compensator class by ``method``."""


def _linear_reach(values):
    k_v, y0 = values['k_v'], values['y0']
    return y0 + k_v * values['v_min'], y0 + k_v * values['v_max']


def _rest_setpoint(values):
    return values['k_v'] * values['initial_voltage'] + values['y0'] + values['z0']


def _setpoint_input(topic, note, preview):
    return In(topic, note, exists=lambda values: values['preview'] is preview, trigger=True,
              limits=_linear_reach, initial=_rest_setpoint)


class FeedforwardCompensator(Stage):
    """The feedforward compensator of the loop."""

    name = 'feedforward_compensator'
    params = (
        ParamSpec('method', 'inverse', "Compensator: exact model inverse or the paper's "
                  'observer (eq. 18) [-]', choices=tuple(FEEDFORWARD_CLASSES)),
        *bouc_wen_specs(CALIBRATED_HYSTERESIS, 'identified model'),
        *voltage_limit_specs(CALIBRATED_PLANT.v_min, CALIBRATED_PLANT.v_max, 'feedforward'),
        *horizon_specs('prediction', 'how far ahead of each setpoint the one to invert is '
                       'predicted, the delay from a drive to the output'),
        ParamSpec('prediction_order', 2,
                  'Degree of the polynomial through the last setpoints that predicts them [-]',
                  low=0, high=MAX_PREDICTION_ORDER),
        ParamSpec('preview', False,
                  'Invert displacement_setpoint_preview, the setpoint at the horizon from the '
                  'source, instead of predicting it [-]', read_only=True),
        initial_voltage_spec(),
        initial_state_spec('identified model'),
        ParamSpec('max_slew_rate', 0.0,
                  'Rate of the output from the held voltage after a supervised activation and '
                  'of the parking ramp; 0 = one step [V/s]', low=0.0),
        *DRIVE_SPECS,
        # One feedforward per setpoint by default: a clock would only add its period.
        *loop_specs('triggered'),
    )
    inputs = (
        _setpoint_input('displacement_setpoint', 'without preview; the trigger of triggered '
                        'timing', False),
        _setpoint_input('displacement_setpoint_preview', 'with preview, instead of the '
                        'setpoint', True),
    )
    outputs = (Out('feedforward_voltage', 'one per setpoint', drive=True),)

    @staticmethod
    def configure(values):
        check_voltage_limits(values)
        return FEEDFORWARD_CLASSES[values['method']](
            BoucWenParams.from_dict(values), values['v_min'], values['v_max'],
            prediction_samples=horizon_samples(values, 'prediction'),
            prediction_order=values['prediction_order'])

    def rest(self, compensator, voltage):
        """Rest in the state ``z0`` until it has driven, then in the state the ramp leads to."""
        if not self._driven:
            compensator.reset(v=voltage, z=self.values['z0'])
        else:
            compensator.reset(v=voltage, z=self._rested_z(compensator, voltage))

    def _rested_z(self, compensator, voltage):
        return rested_hysteresis(BoucWenParams.from_dict(self.values),
                                 compensator.model_voltage, compensator.z, voltage)

    def activate(self, compensator, held):
        self._joining = held is not None

    def __init__(self, **kwargs):
        self._driven = False
        super().__init__(**kwargs)

    def update(self, compensator, x):
        self._driven = True
        topic = 'displacement_setpoint_preview' if self.values['preview'] else (
            'displacement_setpoint')
        if not x.received[topic]:
            return None
        setpoint = x[topic]
        preview = setpoint if self.values['preview'] else math.nan
        if not self._joining:
            return compensator.step(setpoint, preview)
        # After a supervised activation the output moves from the held voltage at
        # max_slew_rate until it meets the inverse; the model follows the limited voltage.
        reach = self.values['max_slew_rate'] / self.values['sample_rate_hz']
        last, z = compensator.voltage, compensator.z
        model_voltage = compensator.model_voltage
        voltage = compensator.step(setpoint, preview)
        if reach == 0.0 or abs(voltage - last) <= reach:
            self._joining = False
            return voltage
        target = last + math.copysign(reach, voltage - last)
        compensator.rest_at(target, rested_hysteresis(BoucWenParams.from_dict(self.values),
                                                      model_voltage, z, target))
        return compensator.voltage

    def health_items(self, compensator):
        return [], {'method': self.values['method']}


main = stage_main(FeedforwardCompensator)


if __name__ == '__main__':
    sys.exit(main())
