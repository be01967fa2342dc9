"""
Time modes of the graph (lockstep, real time, triggered) and their clocks.

In lockstep the plant simulator publishes ``/clock``; real time samples on
the monotonic clock of :mod:`hvi_ros.ros.sample_loop` (docs/ros.md).
"""

from hvi_ros.ros.usage import TopicSpec
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter

__all__ = [
    'CLOCK_TOPIC', 'FOLLOWED_CLOCK', 'TIME_MODES', 'clock_seconds', 'follow_sim_time',
    'steady_clock', 'step_time_ns',
]

TIME_MODES = ('lockstep', 'realtime', 'triggered')
"""Accepted values of the ``time_mode`` parameter."""

CLOCK_TOPIC = '/clock'
"""Topic of the simulated time; remap it into a namespace per lockstep graph."""

FOLLOWED_CLOCK = TopicSpec('subscribes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
                           'Lockstep with follow_clock: the simulated time the node clock '
                           'follows (use_sim_time) [s]')
"""The ``/clock`` subscription of :func:`follow_sim_time`, as the help texts list it."""

_NS_PER_S = 1_000_000_000


def follow_sim_time(node, time_mode, follow_clock=True):
    """In lockstep, unless ``follow_clock`` is False, make ``node``'s clock follow ``/clock``."""
    if time_mode == 'lockstep' and follow_clock:
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])


def step_time_ns(step, sample_rate_hz):
    """
    Return the simulated time of sample ``step`` at ``sample_rate_hz`` [ns].

    Rounded per sample, so that no error accumulates.
    """
    return round(step * _NS_PER_S / sample_rate_hz)


def clock_seconds(stamp):
    """Return a ``builtin_interfaces/Time`` ``stamp`` in seconds."""
    return (stamp.sec * _NS_PER_S + stamp.nanosec) / _NS_PER_S


def steady_clock():
    """Return a monotonic clock, for timers that must not depend on ROS time."""
    return Clock(clock_type=ClockType.STEADY_TIME)
