"""
Tests of the identification node, run as a process over DDS.

The bags are simulated with a known parameter set (not the nodes' defaults,
so that a value set on a target shows): a three-cycle sine drive through
:func:`hvi_ros.core.bouc_wen.simulate_output`, with 2 nm of sensor noise,
written with :class:`hvi_ros.bags.Float64BagWriter`, once stamped as a
recording of hardware and once as a lockstep simulation stamps it. Targets are the real
feedforward compensator (a process) and small parameter nodes in this
process, one that declares only ``k_v`` and ``y0`` (as the hybrid
controller does) and one that refuses every change with a reason.
Everything runs in this module's own ROS domain, on this host only.
"""

from dataclasses import replace
import json
import os

from hvi_ros.bags import Float64BagWriter
from hvi_ros.bags.identification_summary import format_summary
from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.core.bouc_wen import BoucWenParams, monotonicity, simulate_output
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import pytest
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled
from std_srvs.srv import Trigger
import yaml

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
NAMES = ('k_v', 'A', 'beta', 'gamma', 'n', 'y0')
TRUTH = replace(CALIBRATED_HYSTERESIS, k_v=0.8 * CALIBRATED_HYSTERESIS.k_v,
                A=0.7 * CALIBRATED_HYSTERESIS.A, beta=1.2 * CALIBRATED_HYSTERESIS.beta,
                gamma=0.8 * CALIBRATED_HYSTERESIS.gamma, y0=2e-7)
NOISE_M = 2e-9


def assert_close_to_truth(values):
    for name in NAMES:
        truth = getattr(TRUTH, name)
        # The noise limits the fit; y0 is compared with the loop's size.
        tolerance = 0.03 * (abs(truth) if name != 'y0' else 1e-6)
        assert abs(values[name] - truth) <= tolerance, (name, values[name], truth)


@pytest.fixture
def env():
    return ros_environment(DOMAIN_ID)


COUNT = 1500
STAMPS = np.arange(COUNT + 1, dtype=np.int64) * 1_000_000 + 1_000_000_000


@pytest.fixture(scope='module')
def run():
    """Return the drive voltage and the noisy displacement it causes, sample by sample."""
    assert monotonicity(TRUTH, 0.0, 150.0).is_monotone
    v = 75.0 - 70.0 * np.cos(2.0 * np.pi * 3.0 * np.arange(COUNT) / COUNT)
    y = simulate_output(v, TRUTH) + np.random.default_rng(1).normal(0.0, NOISE_M, COUNT)
    return v, y


def write_bag(path, voltage, displacement):
    with Float64BagWriter(path, ['drive_voltage', 'measured_displacement']) as writer:
        writer.write_many('drive_voltage', *voltage)
        writer.write_many('measured_displacement', *displacement)
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory, run):
    """Write a recording: voltage at k ms, its displacement half a sample later."""
    v, y = run
    return write_bag(tmp_path_factory.mktemp('identification') / 'run',
                     (STAMPS[:-1], v), (STAMPS[:-1] + 500_000, y))


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory, run):
    """Write a lockstep record: sample k's voltage and the displacement before it share a stamp."""
    v, y = run
    # The displacement of sample k + 1 is the response to the voltage of sample k.
    return write_bag(tmp_path_factory.mktemp('identification') / 'lockstep',
                     (STAMPS[:-1], v), (STAMPS, np.concatenate([[y[0]], y])))


class Rig:
    """Parameter nodes and service clients in this process, with their executor."""

    def __init__(self, context):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.client_node = rclpy.create_node('identification_probe', context=context)
        self.executor.add_node(self.client_node)
        self.nodes = [self.client_node]

    def target(self, name, names, reason=None):
        node = rclpy.create_node(name, context=self.context)
        for parameter in names:
            node.declare_parameter(parameter, -1.0)
        if reason is not None:
            node.add_on_set_parameters_callback(
                lambda parameters: SetParametersResult(successful=False, reason=reason))
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def call(self, kind, service, request):
        client = self.client_node.create_client(kind, service)
        try:
            assert spin_until(self.executor, client.service_is_ready, TIMEOUT), service
            future = client.call_async(request)
            assert spin_until(self.executor, future.done, TIMEOUT), service
            return future.result()
        finally:
            self.client_node.destroy_client(client)

    def parameters(self, node, names=NAMES):
        answer = self.call(GetParameters, f'{node}/get_parameters',
                           GetParameters.Request(names=list(names)))
        return {name: value.double_value for name, value in zip(names, answer.values)}

    def close(self):
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()


@pytest.fixture
def rig(context):
    rig = Rig(context)
    yield rig
    rig.close()


def test_identify_service_serves_and_sets_the_values_on_targets(bag, env, rig, start_process):
    controller_like = rig.target('hvi_test_controller', ('k_v', 'y0'))
    compensator = start_process('feedforward_compensator', env)
    identification = start_process('identification', env, parameters={
        'bag_path': str(bag), 'identify_on_start': False, 'target_timeout_s': 20.0,
        'target_nodes': ['/feedforward_compensator', '/hvi_test_controller']})

    answer = rig.call(Trigger, '/identification/identify', Trigger.Request())
    assert answer.success, (answer.message, identification.stderr(), compensator.stderr())

    served = rig.parameters('/identification')
    assert_close_to_truth(served)
    assert rig.parameters('/feedforward_compensator') == served
    assert {name: controller_like.get_parameter(name).value for name in ('k_v', 'y0')} == {
        name: served[name] for name in ('k_v', 'y0')}
    # A result is not a setting: a change from outside is refused.
    refused = rig.call(SetParameters, '/identification/set_parameters', SetParameters.Request(
        parameters=[Parameter('k_v', Parameter.Type.DOUBLE, 1.0).to_parameter_msg()]))
    assert not refused.results[0].successful
    assert 'identification result' in refused.results[0].reason
    assert rig.parameters('/identification')['k_v'] == served['k_v']


def test_start_identification_writes_files_and_reports_a_refusal(tmp_path, lockstep_bag, env,
                                                                 rig, start_process):
    rig.target('hvi_test_refuser', NAMES, reason='frozen for the test')
    output_params, output_report = tmp_path / 'params.yaml', tmp_path / 'report.json'
    identification = start_process('identification', env, parameters={
        'bag_path': str(lockstep_bag), 'align': 'sequence', 'exit_when_done': True,
        'output_params': str(output_params),
        'output_report': str(output_report), 'target_nodes': ['/hvi_test_refuser'],
        'target_timeout_s': 10.0})
    assert spin_until(rig.executor, lambda: identification.returncode is not None, TIMEOUT)

    assert identification.returncode == 1, identification.stderr()
    log = identification.stderr()
    assert 'hvi_test_refuser did not take the identified values: refused: frozen for the test' \
        in log
    written = yaml.safe_load(output_params.read_text())['/**']['ros__parameters']
    assert_close_to_truth(written)
    # The record starts at rest from z = 0; the fitted initial state is written.
    assert abs(written['z0']) < 0.01e-6
    assert output_report.is_file()


def test_node_and_hvi_identify_scan_the_same_delays(tmp_path, env, start_process):
    """
    A record with a slow vibration the model lacks, so the delays are scanned.

    The node runs the kernels as Python, hvi-identify compiles them: both
    report the same scan and print the same line.
    """
    t = np.arange(5000) * 1e-4
    v = 45.0 - 45.0 * np.cos(2.0 * np.pi * 60.0 * t)
    stack = BoucWenParams.from_micrometres(k_v=0.3103, A=-0.08597, beta=0.021767,
                                           gamma=0.005768, n=1.51, y0=0.2)
    y = (simulate_output(v, stack) + 1e-7 * np.sin(2.0 * np.pi * 10.0 * t)
         + 20e-9 * np.random.default_rng(0).standard_normal(t.size))
    stamps = 1_000_000_000 + np.arange(t.size, dtype=np.int64) * 100_000
    bag = write_bag(tmp_path / 'vibration', (stamps, v), (stamps + 50_000, y))
    report = tmp_path / 'report.json'
    node = start_process('identification', env, parameters={
        'bag_path': str(bag), 'exit_when_done': True, 'output_report': str(report)})
    # With Python kernels the fits take a minute or more on a loaded machine.
    assert node.wait(scaled(300.0)) == 0, node.stderr()

    expected = identify_bag(bag)
    assert expected.verdict.delay is not None
    assert json.loads(report.read_text())['verdict']['delay'] == expected.to_dict()[
        'verdict']['delay']
    line = next(line for line in format_summary(expected).splitlines()
                if line.startswith('  input delay: '))
    assert f']: {line}\n' in node.stderr()


@pytest.fixture(scope='module')
def micrometre_bag(tmp_path_factory, run):
    """Write the recording with the displacement in micrometres instead of metres."""
    v, y = run
    return write_bag(tmp_path_factory.mktemp('identification') / 'micrometres',
                     (STAMPS[:-1], v), (STAMPS[:-1] + 500_000, 1e6 * y))


def test_refused_model_sets_nothing_and_says_why(tmp_path, micrometre_bag, env, rig,
                                                 start_process):
    """A unit mistake: success=False with the reason, no target touched, no params file."""
    target = rig.target('hvi_test_target', NAMES)
    output_params, output_report = tmp_path / 'params.yaml', tmp_path / 'report.json'
    start_process('identification', env, parameters={
        'bag_path': str(micrometre_bag), 'identify_on_start': False,
        'output_params': str(output_params), 'output_report': str(output_report),
        'target_nodes': ['/hvi_test_target']})

    answer = rig.call(Trigger, '/identification/identify', Trigger.Request())
    assert not answer.success
    assert answer.message.startswith('model refused: the displacement spans ')
    assert 'the displacement looks like micrometres' in answer.message
    assert answer.message.endswith('nothing was set and no parameter file written')
    assert {name: target.get_parameter(name).value for name in NAMES} == dict.fromkeys(
        NAMES, -1.0)
    assert not output_params.exists()
    assert yaml.safe_load(output_report.read_text())['verdict']['status'] == 'refused'
    listed = rig.call(ListParameters, '/identification/list_parameters',
                      ListParameters.Request())
    assert not set(NAMES) & set(listed.result.names)


def test_output_location_is_checked_before_the_bag(tmp_path, env, start_process):
    """An output in a missing folder is the error, whatever the bag (here: none)."""
    node = start_process('identification', env, parameters={
        'bag_path': str(tmp_path / 'missing'),
        'output_report': str(tmp_path / 'no_folder' / 'report.json')})
    assert node.wait(TIMEOUT) == 1, node.stderr()
    log = node.stderr()
    assert f'cannot write the results: {tmp_path / "no_folder"} is not a directory' in log
    assert 'no such file or directory' not in log


def test_bad_bag_is_a_clear_error(tmp_path, env, start_process):
    corrupt = tmp_path / 'corrupt'
    corrupt.mkdir()
    (corrupt / 'corrupt.mcap').write_bytes(b'\x89MCAP0\r\n' + bytes(100))
    cases = {'no such file or directory': tmp_path / 'missing', 'cannot read bag': corrupt}
    nodes = {text: start_process('identification', env, parameters={'bag_path': str(path)})
             for text, path in cases.items()}
    for text, node in nodes.items():
        assert node.wait(TIMEOUT) == 1, node.stderr()
        log = node.stderr()
        assert 'identification failed: ' in log and text in log
        assert 'Traceback' not in log


SLOW_ANSWERS = """
import time
import rclpy.task

_schedule = rclpy.task.Future._schedule_or_invoke_done_callbacks


def _late(future):
    # A service answer's future, bound to the executor that took it.
    if future._executor() is not None and not isinstance(future, rclpy.task.Task):
        time.sleep(0.3)
    _schedule(future)


rclpy.task.Future._schedule_or_invoke_done_callbacks = _late
"""
"""
Injected into the node: the thread that takes a service answer pauses for 0.3 s (three
spin slices) between showing the answer and scheduling its callbacks, as a loaded machine
may pause it.
"""


@pytest.mark.parametrize('answers', ['prompt', 'slow'])
def test_exit_when_done_sets_the_targets_and_exits_cleanly(answers, tmp_path, bag, env, rig,
                                                           start_process):
    """exit_when_done: the target takes the values, status 0, no task left to fail."""
    if answers == 'slow':
        (tmp_path / 'sitecustomize.py').write_text(SLOW_ANSWERS)
        env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(tmp_path),
                                                          env.get('PYTHONPATH')]))
    target = rig.target('hvi_test_exit_target', NAMES)
    identification = start_process('identification', env, parameters={
        'bag_path': str(bag), 'exit_when_done': True, 'target_nodes': ['/hvi_test_exit_target'],
        'target_timeout_s': 20.0})
    assert spin_until(rig.executor, lambda: identification.returncode is not None, TIMEOUT)

    log = identification.stderr()
    assert identification.returncode == 0, log
    assert_close_to_truth({name: target.get_parameter(name).value for name in NAMES})
    # An answer's handler left running into the shutdown fails in a task no one awaits.
    assert 'never retrieved' not in log and 'Destroyable' not in log, log
