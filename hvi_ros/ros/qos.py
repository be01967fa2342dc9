"""
Quality-of-service profiles of the loop topics, defined once for every node.

Every loop topic (``displacement``, ``measured_displacement``,
``displacement_setpoint``, ``feedforward_voltage``, ``drive_voltage`` and the
lockstep ``/clock``) is published with :func:`publisher_qos`: reliable,
transient local, keep last 100 in real time (:data:`LOOP_PUBLISHER_QOS`) and
keep last 10 000 in lockstep (:data:`LOCKSTEP_PUBLISHER_QOS`).

* **Reliable**: in lockstep every sample is one step of the simulation; a
  dropped message stops the loop, and a reordered one would pair inputs of
  different samples.
* **Keep last 100**: lockstep has at most one message per topic in flight
  between the loop's nodes, so a depth of 100 never drops one, and in real
  time it absorbs a burst of a few milliseconds at 10 kHz without growing
  without bound. An observer outside the loop (a recorder) that falls more
  than 100 samples behind loses the oldest ones.
* **Keep last 10 000 in lockstep**: the graph in one process runs thousands
  of samples a second. A sample that did not reach an observer outside the
  loop (its middleware thread held up on a loaded machine, the packet
  dropped) is sent again from the writer's history when the observer asks;
  with 100 samples the history had moved on within tens of milliseconds,
  and the experiment's observer lost outputs. 10 000 samples cover seconds.
* **Transient local** (both ends in lockstep): the nodes are separate
  processes that discover each other in any order. The time master can see
  only its own connections, not whether, say, the sensor's publisher has
  matched the controller's subscription. With a volatile topic a first
  sample published before that match would be lost and the loop would
  stall; a transient-local reader receives what was published before it
  matched (up to the depth). That makes the start of a lockstep run
  independent of discovery order. A transient-local publisher also serves
  volatile and best-effort subscribers (plotters, ``ros2 topic echo``,
  hardware drivers), so offering it costs no compatibility.

Subscriptions use :func:`subscription_qos`: transient local in lockstep, and
reliable volatile in real time, so that a publisher with default QoS (for
instance ``ros2 topic pub``) can drive a real-time node. A reliable
subscription does not connect to a best-effort publisher, and a hardware
sensor driver usually publishes with the sensor-data profile (best effort,
volatile). The subscription of the measured displacement therefore takes a
read-only choice, ``'reliable'`` (default) or ``'best_effort'``
(:data:`rclpy.qos.qos_profile_sensor_data`, which connects to any publisher
but may drop samples, so it is refused in lockstep).

:data:`INPUT_QOS` (reliable, volatile, keep last 10) serves optional
external inputs whose latest value is held, such as the plant's
``disturbance``.
"""

from hvi_ros.core.choices import require_choice
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy,
)

__all__ = [
    'INPUT_QOS', 'LOCKSTEP_DEPTH', 'LOCKSTEP_PUBLISHER_QOS', 'LOOP_DEPTH', 'LOOP_PUBLISHER_QOS',
    'OBSERVER_QOS', 'RELIABILITY_CHOICES', 'publisher_qos', 'subscription_qos',
]

LOOP_DEPTH = 100
"""History depth of the loop topics [messages]."""

LOCKSTEP_DEPTH = 10000
"""History depth of the loop topics' publishers in lockstep [messages]."""

RELIABILITY_CHOICES = ('reliable', 'best_effort')
"""Accepted values of a node's subscription reliability parameter."""

LOOP_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publisher profile of every loop topic in real time."""

LOCKSTEP_PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOCKSTEP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publisher profile of every loop topic in lockstep."""

_LOCKSTEP_SUBSCRIPTION_QOS = LOOP_PUBLISHER_QOS

_REALTIME_SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=LOOP_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
"""Subscription profile of optional external inputs whose latest value is held."""

OBSERVER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscription profile of an observer outside the loop (a recorder, a test) that must
keep every sample of a lockstep run however far it falls behind: reliable, transient local
and a history deep enough that its reader never drops one."""


def subscription_qos(time_mode, reliability='reliable'):
    """
    Return the subscription profile of a loop topic.

    Parameters
    ----------
    time_mode : str
        ``'lockstep'`` or ``'realtime'``.
    reliability : str, optional
        One of :data:`RELIABILITY_CHOICES`; ``'best_effort'`` selects the
        sensor-data profile, for hardware drivers that publish with it.

    Returns
    -------
    rclpy.qos.QoSProfile
        The profile.

    Raises
    ------
    ValueError
        If ``reliability`` is unknown, or best effort is asked in lockstep.

    """
    require_choice('reliability', reliability, RELIABILITY_CHOICES)
    if reliability == 'best_effort':
        if time_mode == 'lockstep':
            raise ValueError('lockstep needs every sample: best_effort is for real time only')
        return qos_profile_sensor_data
    return _LOCKSTEP_SUBSCRIPTION_QOS if time_mode == 'lockstep' else _REALTIME_SUBSCRIPTION_QOS


def publisher_qos(time_mode):
    """
    Return the publisher profile of a loop topic.

    Parameters
    ----------
    time_mode : str
        ``'lockstep'`` or ``'realtime'``.

    Returns
    -------
    rclpy.qos.QoSProfile
        :data:`LOCKSTEP_PUBLISHER_QOS` or :data:`LOOP_PUBLISHER_QOS`.

    """
    return LOCKSTEP_PUBLISHER_QOS if time_mode == 'lockstep' else LOOP_PUBLISHER_QOS
