"""
Run nodes of the graph as separate processes, without ``ros2 launch``.

The graph experiment, the integration tests and the benchmarks start nodes
as their console scripts run them, confined to one ROS domain on this host.
"""

import os
import signal
import subprocess
import sys
import tempfile

from hvi_ros.ros.registry import LOOP_NODES
import yaml

__all__ = [
    'GRAPH_NODES', 'NodeProcess', 'RECORDING_PLANT', 'format_value', 'node_command',
    'node_marker', 'recording_parameters', 'ros_environment', 'start_graph',
]

GRAPH_NODES = LOOP_NODES
"""The nodes of the simulated loop, in start order."""

RECORDING_PLANT = {'expected_displacement_subscribers': 2}
"""Plant parameters of a recorded lockstep run: sample 0 waits for the sensor and the recorder."""


def recording_parameters(output=''):
    """
    Return the parameters of a bag_recorder that records a lockstep run from sample 0.

    It subscribes ``displacement`` last, for a plant with :data:`RECORDING_PLANT`;
    ``output`` is the bag folder (empty: the recorder's default name).
    """
    parameters = {'use_sim_time': True, 'subscribe_last': 'displacement'}
    if output:
        parameters['output'] = output
    return parameters


def ros_environment(domain_id, base=None):
    """Return ``base`` (``os.environ``) with ROS in domain ``domain_id``, localhost only."""
    env = dict(os.environ if base is None else base)
    env.update(ROS_DOMAIN_ID=str(int(domain_id)), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    return env


def format_value(value):
    """Return the YAML text of a parameter ``value`` for ``-p``; floats keep a decimal point."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        text = repr(value)
        if text in ('inf', '-inf', 'nan'):
            return {'inf': '.inf', '-inf': '-.inf', 'nan': '.nan'}[text]
        mantissa, _, exponent = text.partition('e')
        if '.' not in mantissa:
            mantissa += '.0'
        return mantissa + ('e' + exponent if exponent else '')
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_value(item) for item in value) + ']'
    text = str(value)
    if isinstance(value, str) and not _reads_back(text):
        # Text that YAML reads as something else ('', '1', 'true'): quoted.
        return "'" + text.replace("'", "''") + "'"
    return text


def _reads_back(text):
    try:
        return yaml.safe_load(text) == text
    except yaml.YAMLError:
        return False


def node_marker(node):
    """Return what the command line of ``node``'s process, and no other node's, contains."""
    return f'hvi_ros.nodes.entry_points {node} '


def node_command(node, namespace='', parameters=None, params_files=(), remaps=(),
                 python_options=(), executor=None, arguments=()):
    """
    Return the command line that runs one node.

    Parameters
    ----------
    node : str
        Module name in :mod:`hvi_ros.nodes`, e.g. ``'plant_simulator'``.
    namespace : str, optional
        Node namespace, e.g. ``'/a'``.
    parameters : mapping, optional
        Parameter values by name, given with ``-p`` after the files, so they win.
    params_files : sequence of str, optional
        Parameter files, applied in order.
    remaps : sequence of (str, str), optional
        Remapping rules ``(from, to)``.
    python_options : sequence of str, optional
        Interpreter options before ``-m``, e.g. to profile the node.
    executor : str, optional
        ``--executor`` of the node; None leaves its default.
    arguments : sequence of str, optional
        Further options of the executable, before ``--ros-args``.

    Returns
    -------
    list of str

    """
    command = [sys.executable, *python_options, '-m', 'hvi_ros.nodes.entry_points', node,
               *arguments]
    if executor is not None:
        command += ['--executor', executor]
    command.append('--ros-args')
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    for source, target in remaps:
        command += ['-r', f'{source}:={target}']
    for path in params_files:
        command += ['--params-file', str(path)]
    for name, value in (parameters or {}).items():
        command += ['-p', f'{name}:={format_value(value)}']
    return command


class NodeProcess:
    """
    One node running as a child process, its output kept in temporary files.

    Parameters
    ----------
    node : str
        Module name in :mod:`hvi_ros.nodes`.
    env : mapping
        Environment of the process, see :func:`ros_environment`.
    namespace, parameters, params_files, remaps, python_options, executor, arguments : optional
        As for :func:`node_command`.
    process_group : int, optional
        Process group to start in; 0 starts a new one.
    node_parameters : mapping, optional
        Parameter values by node name, for a process that runs several nodes.

    """

    def __init__(self, node, env, namespace='', parameters=None, params_files=(), remaps=(),
                 python_options=(), executor=None, process_group=None, node_parameters=None,
                 arguments=()):
        self.node = node
        self._folder = tempfile.TemporaryDirectory()
        params_files = list(params_files)
        node_parameters = {name: values for name, values in (node_parameters or {}).items()
                           if values}
        if node_parameters:
            # A -p rule reaches every node of the process: a file of node keys, after the
            # others, reaches each node alone.
            path = os.path.join(self._folder.name, 'parameters.yaml')
            with open(path, 'w') as stream:
                stream.write(''.join(
                    f'/**/{name}:\n  ros__parameters:\n' + ''.join(
                        f'    {key}: {format_value(value)}\n' for key, value in values.items())
                    for name, values in node_parameters.items()))
            params_files.append(path)
        self.command = node_command(node, namespace, parameters, params_files, remaps,
                                    python_options, executor, arguments)
        self._stdout = tempfile.TemporaryFile()
        self._stderr = tempfile.TemporaryFile()
        self._process = subprocess.Popen(self.command, env=dict(env), stdout=self._stdout,
                                         stderr=self._stderr, process_group=process_group)

    @property
    def pid(self):
        """Process id."""
        return self._process.pid

    @property
    def returncode(self):
        """Exit code, or None while the process runs."""
        return self._process.poll()

    def wait(self, timeout):
        """Wait at most ``timeout`` [s]; return the exit code, None if it still runs."""
        try:
            return self._process.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        """
        Send ``sig`` and wait ``timeout`` [s]; kill the process if it does not end in time.

        Return the exit code, None if the process had to be killed.
        """
        if self.returncode is None:
            self._process.send_signal(sig)
        code = self.wait(timeout)
        if code is None:
            self._process.kill()
            self._process.wait()
        return code

    def _read(self, stream):
        stream.flush()
        stream.seek(0)
        return stream.read().decode(errors='replace')

    def stdout(self):
        """Return what the process wrote to stdout so far."""
        return self._read(self._stdout)

    def stderr(self):
        """Return what the process wrote to stderr so far (the ROS log)."""
        return self._read(self._stderr)

    def close(self):
        """Kill the process if it still runs and release its files."""
        if self.returncode is None:
            self._process.kill()
            self._process.wait()
        self._stdout.close()
        self._stderr.close()


def start_graph(env, namespace='', parameters=None, params_files=(), remaps=(),
                nodes=GRAPH_NODES, executor=None, one_process=False):
    """
    Start the nodes of the loop, one process each or all in one, in lockstep unless told otherwise.

    Parameters
    ----------
    env : mapping
        Environment of the processes, see :func:`ros_environment`.
    namespace, params_files, remaps, executor : optional
        As for :func:`node_command`, for every node.
    parameters : mapping, optional
        Parameter values by node name, each a mapping by parameter name.
    nodes : sequence of str, optional
        Which nodes, in start order.
    one_process : bool, optional
        True runs the nodes in one process.

    Returns
    -------
    dict
        :class:`NodeProcess` by node name (the same one with ``one_process``).

    """
    parameters = {node: {'time_mode': 'lockstep', **(parameters or {}).get(node, {})}
                  for node in nodes}
    if one_process:
        process = NodeProcess('one_process', env, namespace=namespace,
                              params_files=params_files, remaps=remaps, executor=executor,
                              node_parameters=parameters, arguments=('--nodes', ','.join(nodes)))
        return dict.fromkeys(nodes, process)
    return {node: NodeProcess(node, env, namespace=namespace, parameters=parameters[node],
                              params_files=params_files, remaps=remaps, executor=executor)
            for node in nodes}
