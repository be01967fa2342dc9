"""
The example platform's outer isolation loop through the ROS graph in real time.

Every node runs as its own process, up from the first window to the last, so
every window (``WINDOWS``) sees the same graph and timing.
"""

from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.lifecycle_client import bring_up, LifecycleClient
from hvi_ros.ros.platform_description import start_platform
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64
import yaml

__all__ = ['IsolationGraphError', 'MEASURED_TOPICS', 'WINDOWS', 'run_isolation_graph']

MEASURED_TOPICS = ('floor_displacement', 'payload_displacement')
"""Topics of the outer loop that the run records."""

WINDOWS = {
    'passive': ('hybrid', 'passive'),
    'latency': ('hybrid', 'active'),
    'hybrid': ('hybrid', 'active'),
    'open_loop': ('open_loop', 'active'),
}
"""The windows, in order: name -> (the legs' mode, the outer loop's mode)."""

_TIMEOUT_S = 120.0


class IsolationGraphError(RuntimeError):
    """A node process that ended, or a service that did not answer."""


class _Recorder(Node):
    """Keeps the outer loop's measurements of the current window, with their stamps."""

    def __init__(self, namespace, **kwargs):
        super().__init__('isolation_recorder', **kwargs)
        self.window = None
        self.samples = {}
        for topic in MEASURED_TOPICS:
            self.create_subscription(
                Float64, f'{namespace}/{topic}',
                lambda msg, info, topic=topic: self._keep(topic, info, msg.data),
                subscription_qos('realtime'))

    def _keep(self, topic, info, value):
        if self.window is not None:
            self.samples.setdefault((self.window, topic), []).append(
                (info['source_timestamp'] * 1e-9, value))

    def count(self, window):
        return min(len(self.samples.get((window, topic), ())) for topic in MEASURED_TOPICS)


def run_isolation_graph(platform, domain_id, say, latency_of, settle_s=3.0, window_s=8.0):
    """
    Run the outer loop through the ROS graph and record every window.

    Parameters
    ----------
    platform : hvi_ros.ros.platform_description.Platform
        The platform, with its outer loop.
    domain_id : int
        ROS domain of the run (this host only).
    say : callable
        Takes a progress line.
    latency_of : callable
        ``latency_of(record) -> seconds`` from the windows recorded so far.
    settle_s, window_s : float, optional
        Settling before each window and its length [s].

    Returns
    -------
    dict
        ``series`` (``{(window, topic): (t [s], value [m]) rows}``), ``latency_s``, ``rate_hz``.

    Raises
    ------
    IsolationGraphError
        If a node process ends, or a service or a window does not complete.

    """
    rate = _sample_rate(platform)
    env = ros_environment(domain_id)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    say(f'starting the platform: {len(platform.legs)} legs and the outer loop, '
        f'real time at {rate:g} Hz')
    processes = start_platform(platform, env, 'outer_loop', parameters={
        'isolation_controller': {'mode': 'passive', 'latency_s': 0.0}})
    recorder = _Recorder(platform.namespace, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    controllers = {leg.name: AsyncParameterClient(recorder, leg.resolve('hybrid_controller'))
                   for leg in platform.legs}
    outer = AsyncParameterClient(recorder, f'{platform.namespace}/isolation_controller')

    def check_alive():
        ended = [f'{namespace}/{name}' for (namespace, name), process in processes.items()
                 if process.returncode is not None]
        if ended:
            raise IsolationGraphError('ended: ' + ', '.join(ended) + '\n' + '\n'.join(
                processes[key].stderr()[-2000:] for key in processes
                if processes[key].returncode is not None))

    def wait(condition, what):
        if not spin_until(executor, lambda: condition() or any(
                process.returncode is not None for process in processes.values()), _TIMEOUT_S):
            raise IsolationGraphError(f'{what} did not complete in {_TIMEOUT_S:g} s')
        check_alive()

    def set_values(client, **values):
        wait(client.services_are_ready, f'parameter services of {client.remote_node_name}')
        future = client.set_parameters([Parameter(name, value=value)
                                        for name, value in values.items()])
        wait(future.done, f'setting {values} on {client.remote_node_name}')
        refused = [result.reason for result in future.result().results if not result.successful]
        if refused:
            raise IsolationGraphError(f'{client.remote_node_name} refused {values}: {refused}')

    result = {'series': {}, 'rate_hz': rate}
    try:
        bring_up([LifecycleClient(recorder, name) for name in platform.managed_nodes()],
                 executor, _TIMEOUT_S)
        say('legs active')
        for window, (leg_mode, outer_mode) in WINDOWS.items():
            for client in controllers.values():
                set_values(client, mode=leg_mode)
            if window == 'hybrid':
                result['latency_s'] = latency_of(result)
                say(f'loop latency measured end to end: {result["latency_s"] * 1e3:.1f} ms')
                set_values(outer, latency_s=result['latency_s'])
            set_values(outer, mode=outer_mode)
            say(f'window {window}: legs {leg_mode}, outer loop {outer_mode}; settling '
                f'{settle_s:g} s, recording {window_s:g} s')
            recorder.window = None
            spin_until(executor, lambda: False, settle_s)
            check_alive()
            recorder.window = window
            wait(lambda: recorder.count(window) >= window_s * rate, f'window {window}')
            recorder.window = None
            for topic in MEASURED_TOPICS:
                result['series'][window, topic] = np.array(recorder.samples[window, topic])
    finally:
        for process in processes.values():
            process.stop()
        for process in processes.values():
            process.close()
        executor.remove_node(recorder)
        recorder.destroy_node()
        rclpy.shutdown(context=context)
    return result


def _sample_rate(platform):
    document = yaml.safe_load(platform.params_file.read_text())
    # Every node key of the common file carries the platform's rate.
    return float(document['/**/payload_simulator']['ros__parameters']['sample_rate_hz'])
