"""
Stopping the node executables: Ctrl-C of a terminal and of ``ros2 launch``, at any moment.

A terminal's Ctrl-C sends SIGINT to the whole process group; ``ros2
launch`` then forwards SIGINT to each node and escalates to SIGTERM. The
tests start the executables as the console scripts do (``python -m
hvi_ros.nodes.entry_points``), with SIGINT at its default disposition as a
terminal leaves it, and send those signals by hand: once the lockstep loop
runs, and in a storm that starts as soon as a process has its handlers,
so that signals land during the imports, the start-up, the spinning and
the teardown. Every node must end with status 0 and no traceback.
test_launch_file.py interrupts the launch file itself where ``launch`` is
installed.

A real error, in contrast, must end the process with a non-zero status
and its traceback: a callback that raises, and a teardown that raises
after a requested stop.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

from hvi_ros.bags import Float64BagWriter
from hvi_ros.nodes.entry_points import NODE_EXECUTABLES
from hvi_ros.ros.graph_processes import GRAPH_NODES, ros_environment
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
START_TIMEOUT = scaled(60.0)
STOP_TIMEOUT = scaled(30.0)
STORM_PERIOD_S = 0.02


@pytest.fixture
def env():
    """Return the environment of the node processes."""
    return ros_environment(DOMAIN_ID)


def _signal_mask(pid, field):
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith(field + ':'):
                return int(line.split()[1], 16)
    raise AssertionError(f'no {field} in /proc/{pid}/status')


def _catches(pid, number):
    try:
        return bool(_signal_mask(pid, 'SigCgt') >> (number - 1) & 1)
    except FileNotFoundError:  # the process has ended already
        return False


def _assert_default_sigint(process):
    assert not _signal_mask(process.pid, 'SigIgn') >> (signal.SIGINT - 1) & 1, (
        f'{process.node} started with SIGINT ignored: the test would prove nothing')


def _wait_until(condition, timeout):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _send(pid, number):
    try:
        os.kill(pid, number)
    except ProcessLookupError:  # ended meanwhile
        pass


def _assert_clean(processes):
    codes = {process.node: process.wait(STOP_TIMEOUT) for process in processes}
    logs = '\n'.join(f'--- {process.node} (exit {codes[process.node]})\n'
                     f'{process.stderr()[-3000:]}' for process in processes)
    assert all(code == 0 for code in codes.values()), logs
    assert 'Traceback' not in logs and 'KeyboardInterrupt' not in logs, logs


def _where_they_hang(processes):
    """Return the Python stacks of the processes still running, for the failure message."""
    stuck = [process for process in processes if process.returncode is None]
    for process in stuck:  # faulthandler (on in every node) dumps every thread's stack
        _send(process.pid, signal.SIGABRT)
    _wait_until(lambda: all(process.returncode is not None for process in stuck), 5.0)
    return 'did not stop: ' + '\n'.join(
        f'--- {process.node}\n{process.stderr()[-6000:]}' for process in stuck)


@pytest.fixture
def small_bag(tmp_path):
    """Return a bag of two Float64 topics, for the player and the identification."""
    path = tmp_path / 'small'
    with Float64BagWriter(path, ['drive_voltage', 'measured_displacement']) as writer:
        for k in range(200):
            writer.write('drive_voltage', k * 1_000_000, 15.0 + 0.1 * k)
            writer.write('measured_displacement', k * 1_000_000 + 1, 4e-6 + 1e-8 * k)
    return path


def _parameters(node, tmp_path, bag):
    if node == 'bag_recorder':
        return {'output': str(tmp_path / f'storm_{time.monotonic_ns()}')}
    if node == 'bag_player':
        # Alone in its namespace: no live drive to be a second publisher of.
        return {'bag_path': str(bag), 'loop': True, 'play_drive_voltage': True}
    if node == 'identification':
        return {'identify_on_start': False}
    return None


def test_ctrl_c_and_forwarded_signals_end_a_running_graph_cleanly(
        env, context, start_process, terminal_signals, tmp_path):
    """Group SIGINT, then SIGINT and SIGTERM to each node, several times: all exit 0."""
    recorder = TopicRecorder(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    drives = recorder.record('drive_voltage')
    first = start_process(GRAPH_NODES[0], env, process_group=0)
    processes = [first] + [start_process(node, env, process_group=first.pid)
                           for node in GRAPH_NODES[1:]]
    processes.append(start_process('bag_recorder', env, process_group=first.pid, parameters={
        'output': str(tmp_path / 'run'), 'use_sim_time': True}))
    try:
        for process in processes:
            _assert_default_sigint(process)
        running = spin_until(executor, lambda: len(drives) >= 200 or any(
            process.returncode is not None for process in processes), START_TIMEOUT)
        assert running and all(process.returncode is None for process in processes), (
            '\n'.join(process.stderr()[-1500:] for process in processes))
        os.killpg(first.pid, signal.SIGINT)  # the terminal's Ctrl-C
        for number in (signal.SIGINT, signal.SIGINT, signal.SIGTERM, signal.SIGINT):
            for process in processes:  # what launch forwards, and a user's impatience
                _send(process.pid, number)
            time.sleep(0.05)
        _assert_clean(processes)
    finally:
        executor.remove_node(recorder)
        recorder.destroy_node()


@pytest.mark.parametrize('when', ['starting', 'running'])
def test_signal_storm_ends_every_executable_cleanly(
        env, context, start_process, terminal_signals, tmp_path, small_bag, when):
    """
    SIGINT and SIGTERM every 20 ms, from the start-up or once every node is up.

    ``starting``: from the moment a process has its stop handlers, so the
    storm hits the imports and the start-up; ``running``: once every node
    shows in the ROS graph. Either way it goes on through the teardown.
    """
    # A namespace each, so that every process is told apart in the graph.
    processes = [start_process(node, env, namespace=f'/storm_{node}',
                               parameters=_parameters(node, tmp_path, small_bag))
                 for node in NODE_EXECUTABLES]
    for process in processes:
        _assert_default_sigint(process)
        assert _wait_until(lambda: process.returncode is not None
                           or _catches(process.pid, signal.SIGTERM), START_TIMEOUT), (
            f'{process.node} never installed its stop handlers')
    if when == 'running':
        probe = Node('shutdown_probe', context=context)
        try:
            def namespaces():
                return {namespace for _, namespace in probe.get_node_names_and_namespaces()}

            expected = {f'/storm_{node}' for node in NODE_EXECUTABLES}
            assert _wait_until(lambda: expected <= namespaces(), START_TIMEOUT), (
                f'nodes up in: {sorted(namespaces())}')
        finally:
            probe.destroy_node()
    numbers = (signal.SIGINT, signal.SIGINT, signal.SIGTERM)
    deadline = time.monotonic() + STOP_TIMEOUT
    sent = 0
    while any(process.returncode is None for process in processes):
        assert time.monotonic() < deadline, _where_they_hang(processes)
        for process in processes:
            if process.returncode is None:
                _send(process.pid, numbers[sent % len(numbers)])
        sent += 1
        time.sleep(STORM_PERIOD_S)
    _assert_clean(processes)


def _run_python(code, env, stop_after_s=None):
    """Run a Python program that uses run_node; return (exit code, stderr)."""
    process = subprocess.Popen([sys.executable, '-c', textwrap.dedent(code)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if stop_after_s is not None:
        assert _wait_until(lambda: _catches(process.pid, signal.SIGTERM), START_TIMEOUT)
        time.sleep(stop_after_s)
        process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=STOP_TIMEOUT)
    return process.returncode, stderr


_BROKEN_NODE = """
import time

from hvi_ros.ros import spin
from rclpy.node import Node

spin.TEARDOWN_LIMIT_S = 1.0


class Ticking(Node):
    def __init__(self):
        super().__init__('broken')
        self.create_timer(0.05, self.on_timer)

    def on_timer(self):
        pass


class Broken(Ticking):
{override}

raise SystemExit(spin.run_node(Broken, ['broken']))
"""
"""A node with a timer, run as an executable runs it, with one of its methods overridden."""

_FAILURES = {
    'a callback raises': ("""
        def on_timer(self):
            raise ValueError('broken callback')
        """, None, ('Traceback', 'ValueError: broken callback')),
    'the teardown after Ctrl-C raises': ("""
        def destroy_node(self):
            super().destroy_node()
            raise OSError('could not close')
        """, 0.5, ('OSError: could not close',)),
    'the teardown hangs': ("""
        def destroy_node(self):
            time.sleep(3600)
        """, 0.5, ('in destroy_node',)),
}
"""The failing method, when to send SIGINT (None: never), what stderr must say."""


@pytest.mark.parametrize('failure', list(_FAILURES))
def test_a_failing_node_ends_its_process_with_status_1_and_says_where(env, failure):
    """
    A callback that raises is a failure, not a stop; so is a teardown that raises or hangs.

    The traceback, or the stacks of a teardown that outlives its limit, say
    where it failed.
    """
    override, stop_after_s, said = _FAILURES[failure]
    methods = textwrap.indent(textwrap.dedent(override).strip('\n'), '    ')
    code, stderr = _run_python(_BROKEN_NODE.format(override=methods), env, stop_after_s)
    assert code == 1, stderr
    for text in said:
        assert text in stderr, stderr


def test_a_stop_signal_before_the_node_spins_is_a_clean_stop(env):
    """SIGINT while an executable's main builds its help text: exit 0, no traceback."""
    code, stderr = _run_python("""
        import os
        import signal

        import hvi_ros.ros.usage as usage
        from hvi_ros.nodes.entry_points import run

        formatted = usage.format_usage

        def interrupted(*args, **kwargs):
            os.kill(os.getpid(), signal.SIGINT)
            return formatted(*args, **kwargs)

        usage.format_usage = interrupted
        raise SystemExit(run('reference_generator', ['reference_generator']))
        """, env)
    assert code == 0, stderr
    assert 'Traceback' not in stderr, stderr


def test_stop_signals_that_race_their_own_ignoring_are_not_reported(env, tmp_path):
    """
    A storm on a process that keeps setting its stop signals to be ignored: no report.

    A signal that arrives while the handler becomes SIG_IGN (after Python
    last ran its handlers) makes CPython write "Signal 2 ignored due to
    race condition" with a traceback; a fresh-clone run saw one in a managed
    node's teardown. The program opens that window over and over for a
    second under a storm of SIGINT, and must stay silent.
    """
    # A file, not a pipe: a full pipe would block the program's reports.
    log = tmp_path / 'stderr.txt'
    with log.open('w') as stderr:
        process = subprocess.Popen([sys.executable, '-c', textwrap.dedent("""
            import signal
            import time

            from hvi_ros.ros.shutdown import ignore_stop_signals, install_stop_handlers, STOP

            STOP.request()  # first: a signal then never interrupts the program itself
            install_stop_handlers()
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                for number in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(number, STOP._on_signal)
                ignore_stop_signals()
            """)], env=env, stderr=stderr)
    assert _wait_until(lambda: _catches(process.pid, signal.SIGTERM), START_TIMEOUT)
    sent, deadline = 0, time.monotonic() + STOP_TIMEOUT
    while process.poll() is None and time.monotonic() < deadline:
        _send(process.pid, signal.SIGINT)
        sent += 1
    code = process.wait(STOP_TIMEOUT)
    assert code == 0 and sent > 100, (code, sent, log.read_text()[-3000:])
    assert log.read_text() == '', log.read_text()[-3000:]
