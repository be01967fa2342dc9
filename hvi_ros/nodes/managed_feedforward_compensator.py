"""
Managed (lifecycle) feedforward compensator node.

The node ``feedforward_compensator`` of
:mod:`hvi_ros.nodes.feedforward_compensator` as a ROS 2 managed node: same
name, topics and parameters and, while active, the same behaviour (one
``feedforward_voltage`` per ``displacement_setpoint``). The lifecycle is
that of :mod:`hvi_ros.ros.managed`: setpoints are ignored and nothing is
published outside the active state. The model rests at the held voltage
(``initial_voltage`` until the first deactivation). After activation the
output starts from the held voltage and moves at ``max_slew_rate`` until it
meets the inverse of the setpoint, so a setpoint away from rest does not
make it jump; deactivation ramps the output to ``rest_voltage`` at the same
rate. On both ramps the model's hysteretic state moves with the output, so
the model stays where the stack is.

Parameters beyond the unmanaged node's: ``rest_voltage`` [V],
``fault_timeout_s`` [s] (setpoints rejected, non-finite, for longer than
that while active are a fault: the output is parked at rest through error
processing and the node ends unconfigured) and ``max_slew_rate`` [V/s] of
both ramps (the parking ramp runs at ``sample_rate_hz``, the one after
activation one step per setpoint). ``time_mode`` must be ``realtime``.
"""

import math
import sys
import time

from hvi_ros.core.bouc_wen import BoucWenParams
from hvi_ros.core.bumpless import rested_hysteresis
from hvi_ros.nodes.feedforward_compensator import FeedforwardCompensator, PARAMETERS, TOPICS
from hvi_ros.ros.managed import LIFECYCLE_INTERFACES, managed_parameters, ManagedDrive
from hvi_ros.ros.parameters import ParamSpec
from hvi_ros.ros.spin import node_main

__all__ = ['MANAGED_PARAMETERS', 'MANAGED_TOPICS', 'ManagedFeedforwardCompensator', 'main']

# sample_rate_hz, the rate of the parking ramp, is one of the node's own.
MANAGED_PARAMETERS = managed_parameters(PARAMETERS, (
    ParamSpec('max_slew_rate', 0.0,
              'Rate of the output from the held voltage after activation and of the '
              'parking ramp; 0 = one step [V/s]', low=0.0),
))
"""Parameters of the managed node, SI units."""

MANAGED_TOPICS = TOPICS + LIFECYCLE_INTERFACES
"""Topics and services of the managed node, for its help text."""


class ManagedFeedforwardCompensator(ManagedDrive, FeedforwardCompensator):
    """The feedforward compensator as a managed node, unconfigured after construction."""

    MANAGED_PARAMETERS = MANAGED_PARAMETERS

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._computing = False
        self._joining = False
        self._rejecting_since_ns = None

    @property
    def _output_voltage(self):
        return self._compensator.voltage

    def _start_loop(self):
        self._computing = True
        self._joining = True
        self._rejecting_since_ns = None

    def _stop_loop(self):
        self._computing = False

    def _park(self, voltage):
        state = self._compensator.state
        z = rested_hysteresis(BoucWenParams.from_dict(self._node_parameters.values),
                              state[0], state[1], voltage)
        self._compensator.reset(v=voltage, z=z)

    def _feedforward(self, setpoint):
        if not self._joining:
            return super()._feedforward(setpoint)
        values = self._node_parameters.values
        reach = values['max_slew_rate'] / values['sample_rate_hz']
        last, before = self._compensator.voltage, self._compensator.state.copy()
        voltage = super()._feedforward(setpoint)
        if reach == 0.0 or abs(voltage - last) <= reach:
            self._joining = False
            return voltage
        # The stack gets the limited voltage: the model moves there instead,
        # keeping the setpoint history of the prediction.
        history = self._compensator.predictor.state.copy()
        self._compensator.state[:] = before
        self._park(last + math.copysign(reach, voltage - last))
        self._compensator.predictor.state[:] = history
        return self._compensator.voltage

    def _tear_down(self):
        self._stop_loop()
        self.destroy_subscription(self._setpoint_subscription)
        self.destroy_lifecycle_publisher(self._publisher)
        self._compensator = None

    def _on_setpoint(self, msg):
        if not self._computing:
            return
        super()._on_setpoint(msg)
        timeout_s = self._node_parameters.values['fault_timeout_s']
        if not self._guard.in_burst or timeout_s <= 0.0:
            self._rejecting_since_ns = None
            return
        now_ns = time.monotonic_ns()
        if self._rejecting_since_ns is None:
            self._rejecting_since_ns = now_ns
        elif now_ns - self._rejecting_since_ns > timeout_s * 1e9:
            self._fail(f'displacement_setpoint rejected for more than {timeout_s:g} s')


main = node_main(ManagedFeedforwardCompensator, 'managed_feedforward_compensator', __doc__,
                 MANAGED_PARAMETERS, MANAGED_TOPICS)


if __name__ == '__main__':
    sys.exit(main())
