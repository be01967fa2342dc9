"""
The launch files: the loop's recording and Ctrl-C on it; the platform's bring-up.

The values that launch arguments set on some nodes (``steps``,
``time_mode``, ...) reach them through a temporary params file, which the
launch removes when it shuts down: no launch leaves a file in the temporary
folder.

``record:=true`` starts bag_recorder inside the launch and makes the plant
wait for it, so a run of ``steps`` samples leaves one message per sample on
every loop topic (``steps`` setpoints, feedforward and drive voltages,
displacements and measurements), each stamped with its sample's time. Ctrl-C (SIGINT to
the process group) must end every node with status 0 and no traceback.

The launch tests run the installed launch file under ``launch`` where both
are available (a ROS machine, ``colcon test``) and are skipped otherwise;
the recording test also runs by hand, with the processes and parameters
that the launch file's ``record`` option uses. ``hvi_platform.launch.py``
must bring every leg's managed nodes to active by its lifecycle events,
record every leg, and stop cleanly on Ctrl-C; without launch, the nodes it
starts are those of ``Platform.nodes``, which ``test_platform.py`` runs.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

from hvi_ros.bags import read_float64_topics
from hvi_ros.nodes.bag_recorder import DEFAULT_TOPICS
from hvi_ros.ros.graph_processes import (
    GRAPH_NODES, recording_parameters, RECORDING_PLANT, ros_environment, start_graph,
)
from hvi_ros.ros.lifecycle_client import LifecycleClient
from hvi_ros.ros.platform_description import load_platform
from hvi_ros.ros.timing import step_time_ns
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
START_TIMEOUT = scaled(60.0)
RUN_TIMEOUT = scaled(120.0)
STOP_TIMEOUT = scaled(30.0)
STEPS = 2000
SAMPLE_RATE_HZ = 10000.0
PLATFORM = load_platform(Path(__file__).resolve().parents[2] / 'config' / 'hvi_platform.yaml')

_LAUNCH = """
    import sys
    from launch import LaunchDescription, LaunchService
    from launch.actions import IncludeLaunchDescription
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    service = LaunchService()
    service.include_launch_description(LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(sys.argv[1]),
        launch_arguments=[argument.split(':=', 1) for argument in sys.argv[2:]])]))
    raise SystemExit(service.run())
    """
"""What ``ros2 launch`` does with a launch file and its arguments."""


def _installed_launch_file(name):
    """Return an installed launch file of hvi_ros, or skip without launch."""
    pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    packages = pytest.importorskip('ament_index_python.packages')
    try:
        share = packages.get_package_share_directory('hvi_ros')
    except packages.PackageNotFoundError:
        pytest.skip('hvi_ros is not installed in an ament prefix (colcon build, source it)')
    return os.path.join(share, 'launch', name)


class Launch:
    """The launch file running under launch, its own process group, output in a file."""

    def __init__(self, tmp_path, name, *arguments):
        self._log = open(tmp_path / 'launch.log', 'w+')
        # A temporary folder of its own, to see what the launch leaves there.
        self.temporary_folder = tmp_path / 'tmp'
        self.temporary_folder.mkdir(exist_ok=True)
        env = {**ros_environment(DOMAIN_ID), 'TMPDIR': str(self.temporary_folder)}
        self.process = subprocess.Popen(
            [sys.executable, '-c', textwrap.dedent(_LAUNCH), _installed_launch_file(name),
             *arguments], env=env, cwd=tmp_path, stdout=self._log,
            stderr=subprocess.STDOUT, text=True, process_group=0)

    def output(self):
        self._log.flush()
        self._log.seek(0)
        return self._log.read()

    def wait_for(self, text, timeout):
        deadline = time.monotonic() + timeout
        while text not in self.output():
            if self.process.poll() is not None or time.monotonic() > deadline:
                return False
            time.sleep(0.1)
        return True

    def ctrl_c(self):
        """SIGINT to the whole group, as a terminal sends; return the output at the end."""
        os.killpg(self.process.pid, signal.SIGINT)
        self.process.wait(STOP_TIMEOUT)
        return self.output()

    def close(self):
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()
        self._log.close()


@pytest.fixture
def launch(tmp_path, terminal_signals):
    """Start a launch file (the loop's by default) with arguments; kill what is left after."""
    started = []

    def start(*arguments, name='hvi_sim.launch.py'):
        started.append(Launch(tmp_path, name, *arguments))
        return started[-1]

    yield start
    for item in started:
        item.close()


def _assert_clean_stop(output, nodes):
    assert 'Traceback' not in output, output
    finished = [line for line in output.splitlines() if 'process has finished cleanly' in line]
    assert len(finished) == nodes and 'process has died' not in output, output


def _assert_every_sample_recorded(bag, steps):
    """One message per sample on every loop topic, stamped with the sample's time."""
    recorded = read_float64_topics(bag, list(DEFAULT_TOPICS))
    counts = {series.topic: series.values.size for series in recorded.values()}
    assert counts == {f'/{topic}': steps for topic in DEFAULT_TOPICS}
    expected = np.array([step_time_ns(k, SAMPLE_RATE_HZ) for k in range(steps)])
    for series in recorded.values():
        np.testing.assert_array_equal(series.t_ns[:steps], expected, err_msg=series.topic)


def test_ctrl_c_on_the_launch_file_ends_every_node_cleanly(launch):
    """The loop runs, then SIGINT to the group: launch's nodes all finish cleanly."""
    graph = launch()
    assert graph.wait_for('lockstep start', START_TIMEOUT), graph.output()
    time.sleep(scaled(2.0))
    _assert_clean_stop(graph.ctrl_c(), len(GRAPH_NODES))


def test_record_option_records_every_sample_then_ctrl_c_ends_cleanly(launch, tmp_path):
    bag = tmp_path / 'run'
    graph = launch('record:=true', f'bag:={bag}', f'steps:={STEPS}')
    assert graph.wait_for(f'finished {STEPS} samples', RUN_TIMEOUT), graph.output()
    output = graph.ctrl_c()
    _assert_clean_stop(output, len(GRAPH_NODES) + 1)
    _assert_every_sample_recorded(bag, STEPS)
    assert list(graph.temporary_folder.iterdir()) == []


@pytest.mark.parametrize('one_process', ['false', 'true'])
def test_the_values_the_launch_arguments_set_leave_no_temporary_file(launch, one_process):
    """The values of steps and time_mode go to a params file, which the shutdown removes."""
    graph = launch(f'one_process:={one_process}', 'steps:=200', 'time_mode:=lockstep')
    assert graph.wait_for('finished 200 samples', RUN_TIMEOUT), graph.output()
    assert list(graph.temporary_folder.iterdir()), 'the file is there while the nodes run'
    _assert_clean_stop(graph.ctrl_c(), 1 if one_process == 'true' else len(GRAPH_NODES))
    assert list(graph.temporary_folder.iterdir()) == []


def test_recording_as_the_launch_file_does_it_loses_no_sample(tmp_path, start_process):
    """The record option's processes and parameters, started by hand."""
    env = ros_environment(DOMAIN_ID)
    bag = tmp_path / 'by_hand'
    recorder = start_process('bag_recorder', env, parameters=recording_parameters(str(bag)))
    graph = start_graph(env, parameters={'plant_simulator': {**RECORDING_PLANT, 'steps': STEPS}})
    try:
        plant = graph['plant_simulator']
        deadline = time.monotonic() + RUN_TIMEOUT
        while f'finished {STEPS} samples' not in plant.stderr():
            assert time.monotonic() < deadline and plant.returncode is None, plant.stderr()
            time.sleep(0.1)
        codes = {node: process.stop(signal.SIGINT) for node, process in
                 [('bag_recorder', recorder), *graph.items()]}
        assert codes == dict.fromkeys(codes, 0), recorder.stderr() + plant.stderr()
    finally:
        for process in graph.values():
            process.close()
    _assert_every_sample_recorded(bag, STEPS)


def test_the_platform_launch_brings_every_leg_up_records_it_and_stops_cleanly(
        launch, tmp_path, context):
    bag = tmp_path / 'platform'
    platform = launch('record:=true', f'bag:={bag}', name='hvi_platform.launch.py')
    probe = Node('platform_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    clients = [LifecycleClient(probe, name) for name in PLATFORM.managed_nodes()]
    try:
        for client in clients:
            assert spin_until(executor, lambda: platform.process.poll() is not None
                              or client.get_state(executor, START_TIMEOUT) == 'active',
                              START_TIMEOUT), (client.target, platform.output())
            assert platform.process.poll() is None, platform.output()
        time.sleep(scaled(3.0))
    finally:
        executor.remove_node(probe)
        probe.destroy_node()
    output = platform.ctrl_c()
    _assert_clean_stop(output, len(PLATFORM.nodes('reference', record=str(bag),
                                                  supervise=True)))
    assert list(platform.temporary_folder.iterdir()) == []
    recorded = read_float64_topics(bag, PLATFORM.recorder_topics('reference'))
    for leg in PLATFORM.legs:
        drive = recorded[leg.resolve('drive_voltage')].values
        # Active: the drive follows the leg's own reference about its rest voltage.
        assert drive.size > 50 and np.ptp(drive) > 1.0, (leg.name, drive[-5:])
