"""
Managed (lifecycle) hybrid controller node.

The node ``hybrid_controller`` of :mod:`hvi_ros.nodes.hybrid_controller`
as a ROS 2 managed node: same name, topics, parameters, ``~/reset``
service and, while active, the same real-time behaviour. The lifecycle is
that of :mod:`hvi_ros.ros.managed`; ``drive_voltage`` is published only
while active. Activation takes over the held drive (``initial_voltage``
before the first activation, ``rest_voltage`` after a deactivation): the
first drive is that voltage, in ``pi`` and ``hybrid`` by setting the
integral so that ``v_ff + p e + I`` equals it, and from there the law moves
the drive at most ``max_slew_rate`` per second.

Parameters beyond the unmanaged node's: ``rest_voltage`` [V] and
``fault_timeout_s`` [s]: while active in ``pi`` or ``hybrid``, a
measurement that has been received and then stays away (or is rejected)
for longer than that, counted from the activation at the earliest, is a
fault (the unmanaged node rides it out on feedforward plus the frozen
integral): the node parks the drive at ``rest_voltage`` through error
processing and ends unconfigured. A sensor that has not published yet (a
graph still starting) is not a fault: the node runs stale, as the
unmanaged one does, and says so on ``/diagnostics``. ``time_mode`` must be
``realtime``.
"""

import sys
import time

from hvi_ros.nodes.hybrid_controller import HybridController, PARAMETERS, TOPICS
from hvi_ros.ros.managed import LIFECYCLE_INTERFACES, managed_parameters, ManagedDrive
from hvi_ros.ros.spin import node_main

__all__ = ['MANAGED_PARAMETERS', 'MANAGED_TOPICS', 'ManagedHybridController', 'main']

MANAGED_PARAMETERS = managed_parameters(PARAMETERS)
"""Parameters of the managed node, SI units."""

MANAGED_TOPICS = TOPICS + LIFECYCLE_INTERFACES
"""Topics and services of the managed node, for its help text."""

_MEASUREMENT = 2


class ManagedHybridController(ManagedDrive, HybridController):
    """The hybrid controller as a managed node, unconfigured after construction."""

    MANAGED_PARAMETERS = MANAGED_PARAMETERS

    @property
    def _output_voltage(self):
        return self._law.voltage

    def _start_loop(self):
        self._hold = self._law.voltage
        self._active_since_ns = time.monotonic_ns()
        self._start_sampling()

    def _stop_loop(self):
        if self._sampling is not None:
            self._sampling.destroy()
            self._sampling = None
        self._hold = None

    def _park(self, voltage):
        self._rest(voltage)

    def _tear_down(self):
        self._stop_loop()
        for subscription in self._subscriptions_of_loop:
            self.destroy_subscription(subscription)
        self.destroy_lifecycle_publisher(self._publisher)
        self._law = None

    def _on_reset(self, request, response):
        if self._lifecycle_state != 'active':
            response.success = False
            response.message = f'{self._lifecycle_state}: activation starts the integral afresh'
            return response
        return super()._on_reset(request, response)

    def _on_sample(self, index, now_ns):
        super()._on_sample(index, now_ns)
        timeout_s = self._node_parameters.values['fault_timeout_s']
        if timeout_s <= 0.0 or not self._needs_measurement:
            return
        received = self._received_ns[_MEASUREMENT]
        if received is None:
            return  # no sensor yet (still starting): stale mode, reported, not a fault
        # Counted from the activation at the earliest.
        since = max(received, self._active_since_ns)
        if now_ns - since > timeout_s * 1e9:
            self._fail(f'no fresh measured_displacement for more than {timeout_s:g} s')


main = node_main(ManagedHybridController, 'managed_hybrid_controller', __doc__, MANAGED_PARAMETERS,
                 MANAGED_TOPICS)


if __name__ == '__main__':
    sys.exit(main())
