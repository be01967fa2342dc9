"""
Health of a node, published as diagnostic_msgs/DiagnosticArray on ``/diagnostics``.

A steady-clock timer reports, so a lockstep graph reports too and the loop
does no work for it; the keys and levels are in docs/safety.md.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hvi_ros.ros.timing import steady_clock
from hvi_ros.ros.usage import TopicSpec

__all__ = ['DIAGNOSTICS', 'DIAGNOSTICS_TOPIC', 'ERROR', 'HealthReporter', 'OK', 'WARN']

DIAGNOSTICS_TOPIC = '/diagnostics'
"""Topic of the node health reports, absolute as aggregators expect."""

DIAGNOSTICS = TopicSpec('publishes', DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray',
                        'Health report of the node every diagnostics_period_s [-]')
"""The health report, as the help texts list it."""

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
"""Levels of a report."""


def _text(value):
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


class HealthReporter:
    """
    Publish ``node``'s health every ``period_s`` [s] of steady time; 0 publishes nothing.

    ``status()`` returns ``(level, message, values)``, the values a dict of
    key/values; the status is named after the node's fully qualified name.
    """

    def __init__(self, node, period_s, status):
        self._node = node
        self._status = status
        self._publisher = None
        if period_s > 0.0:
            self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
            node.create_timer(period_s, self.publish, clock=steady_clock())

    def report(self):
        """Return the node's current health as one ``DiagnosticStatus``."""
        level, message, values = self._status()
        return DiagnosticStatus(
            level=level, name=self._node.get_fully_qualified_name(), message=message,
            hardware_id='hvi_ros',
            values=[KeyValue(key=key, value=_text(value)) for key, value in values.items()])

    def publish(self):
        """Publish the current health once (if reporting is on)."""
        if self._publisher is None:
            return
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        array.status = [self.report()]
        self._publisher.publish(array)
