"""
Time modes of the graph: lockstep simulated time or real time.

In ``'lockstep'`` the plant simulator is the time master. It publishes
``/clock`` (``rosgraph_msgs/Clock``) and the plant output for a sample, and
advances by exactly one sample per drive voltage it receives, so the graph
runs as fast as its messages go and reproduces the offline loop of
:mod:`hvi_ros.core.closed_loop` sample for sample. The other nodes set
``use_sim_time`` to true, so ``self.get_clock()`` follows ``/clock``, unless
their ``follow_clock`` parameter is false: no node needs its clock in
lockstep, and following ``/clock`` costs each node a callback per sample
(about a third of the lockstep CPU time per sample).

``/clock`` is an absolute name by ROS convention. Two lockstep graphs in one
ROS domain must not share it: give each its namespace and remap the clock
into it, ``--ros-args -r __ns:=/a -r /clock:=clock`` on every node of the
graph (the relative target expands to ``/a/clock``; the remapping also
applies to the ``use_sim_time`` subscription of each node).

In ``'realtime'`` every node samples on the absolute deadlines of
:mod:`hvi_ros.ros.sample_loop` (the monotonic clock, whatever the node clock
does: ``use_sim_time`` does not change the rate) and judges the age of its
inputs on the same clock; no node publishes ``/clock``.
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
"""Topic of the simulated time; remappable, see the module notes."""

FOLLOWED_CLOCK = TopicSpec('subscribes', CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock',
                           'Lockstep with follow_clock: the simulated time the node clock '
                           'follows (use_sim_time) [s]')
"""The ``/clock`` subscription of :func:`follow_sim_time`, as the help texts list it."""

_NS_PER_S = 1_000_000_000


def follow_sim_time(node, time_mode, follow_clock=True):
    """
    Make a node's clock follow ``/clock`` in lockstep.

    Parameters
    ----------
    node : rclpy.node.Node
        A node that is not the time master.
    time_mode : str
        One of :data:`TIME_MODES`; in ``'realtime'`` the node is left as it is.
    follow_clock : bool, optional
        False leaves the node as it is in lockstep too. Lockstep does not
        need the node clock (every node acts on messages), and following
        ``/clock`` costs a callback per sample in each node.

    """
    if time_mode == 'lockstep' and follow_clock:
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])


def step_time_ns(step, sample_rate_hz):
    """
    Return the simulated time of a sample, in whole nanoseconds.

    Parameters
    ----------
    step : int
        Sample index, from 0.
    sample_rate_hz : float
        Sample rate [Hz].

    Returns
    -------
    int
        ``step / sample_rate_hz`` rounded to the nanosecond, computed per
        sample so that rounding does not accumulate.

    """
    return round(step * _NS_PER_S / sample_rate_hz)


def clock_seconds(stamp):
    """
    Return a ``builtin_interfaces/Time`` as seconds.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
        Time with ``sec`` and ``nanosec`` fields.

    Returns
    -------
    float
        Time [s].

    """
    return (stamp.sec * _NS_PER_S + stamp.nanosec) / _NS_PER_S


def steady_clock():
    """
    Return a monotonic clock for waits that must not depend on ROS time.

    Returns
    -------
    rclpy.clock.Clock
        A steady-time clock, for timers that run before ``/clock`` exists.

    """
    return Clock(clock_type=ClockType.STEADY_TIME)
