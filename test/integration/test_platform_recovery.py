"""
The platform supervisor after a staleness fault, between real processes.

One leg of the example platform (``config/platform/leg_a.yaml``) runs as
:func:`hvi_ros.ros.platform_description.start_platform` starts it, with its
``platform_supervisor``; this process brings the leg up. Its sensor process
is then stopped (SIGSTOP) until the controller faults, and resumed (SIGCONT):

* with ``recover`` and ``max_recoveries`` 1 the controller goes through
  error processing to unconfigured, and once the sensor is fresh again the
  supervisor configures and activates it; a second fault leaves it down, and
  the supervisor reports the retry limit;
* with ``recover`` false it stays unconfigured after the sensor is fresh
  again, and the supervisor reports so.
"""

import os
from pathlib import Path
import re
import signal

from diagnostic_msgs.msg import DiagnosticArray
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.lifecycle_client import bring_up, LifecycleClient
from hvi_ros.ros.platform_description import load_platform, MANAGED_NODES, start_platform
from hvi_ros.ros.topic_capture import spin_until
from lifecycle_msgs.msg import TransitionEvent
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(90.0)
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'platform'
CONTROLLER = '/leg_a/hybrid_controller'
SUPERVISOR = '/platform/platform_supervisor'
INPUT = '/leg_a/measured_displacement'
FAULTED = ('errorprocessing', 'unconfigured')
ACTIVATED = ('activating', 'active')
UP = ['configuring', 'inactive', 'activating', 'active']
FAULT = ['deactivating', 'errorprocessing', 'unconfigured']
"""Goal states of the transitions of a bring-up and of a fault."""


class Probe(Node):
    """Keeps the controller's transitions and the supervisor's latest report."""

    def __init__(self, **kwargs):
        super().__init__('recovery_probe', **kwargs)
        self.transitions = []
        self.report, self.controller = {}, {}
        self.create_subscription(
            TransitionEvent, f'{CONTROLLER}/transition_event', lambda msg: self.transitions
            .append((msg.start_state.label, msg.goal_state.label)), 10)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            report = {'message': status.message,
                      **{item.key: item.value for item in status.values}}
            if status.name == SUPERVISOR:
                self.report = report
            elif status.name == CONTROLLER:
                self.controller = report

    def count(self, transition):
        return self.transitions.count(transition)


def _run(context, tmp_path, recover):
    platform_file = tmp_path / 'platform.yaml'
    platform_file.write_text(
        f'platform:\n  namespace: /platform\n  params_file: {CONFIG / "common.yaml"}\n'
        f'  legs:\n    - {{name: leg_a, namespace: /leg_a, params_file: '
        f'{CONFIG / "leg_a.yaml"}}}\n')
    platform = load_platform(platform_file)
    quick = {'diagnostics_period_s': 0.25}
    processes = start_platform(
        platform, ros_environment(DOMAIN_ID), 'reference', supervise=True, parameters={
            **{name: quick for name in MANAGED_NODES},
            'platform_supervisor': {**quick, 'recover': recover, 'max_recoveries': 1,
                                    'fresh_for_s': 0.5}})
    probe = Probe(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    controller = LifecycleClient(probe, CONTROLLER)
    sensor = processes['/leg_a', 'displacement_sensor']
    result = {'states': []}

    def wait(condition, what):
        alive = lambda: all(process.returncode is None for process in processes.values())  # noqa
        assert spin_until(executor, lambda: condition() or not alive(), TIMEOUT), (
            what, probe.transitions, probe.report)
        assert alive(), (what, {key: process.stderr()[-2000:] for key, process
                                in processes.items() if process.returncode is not None})

    def sensor_outage(faults):
        # A sensor the controller has not heard yet is no fault: it must be running.
        wait(lambda: probe.controller.get('stale inputs') == 'none', 'a running controller')
        os.kill(sensor.pid, signal.SIGSTOP)
        try:
            wait(lambda: probe.count(FAULTED) >= faults, 'fault')
        finally:
            os.kill(sensor.pid, signal.SIGCONT)
        probe.controller = {}

    try:
        wait(lambda: probe.count_publishers(f'{CONTROLLER}/transition_event'), 'controller')
        bring_up([LifecycleClient(probe, name) for name in platform.managed_nodes()],
                 executor, TIMEOUT)
        wait(lambda: probe.report.get('/leg_a state') == 'up', 'supervisor report')
        sensor_outage(1)
        if recover:
            wait(lambda: probe.count(ACTIVATED) >= 2, 'recovery')
            result['states'].append(controller.get_state(executor, TIMEOUT))
            wait(lambda: probe.report.get('/leg_a state') == 'up', 'report of the recovery')
            result['after recovery'] = dict(probe.report)
            sensor_outage(2)
        ending = 'retry limit of 1 reached' if recover else 'recovery off'
        wait(lambda: probe.report.get('/leg_a state', '').endswith(ending), 'left down')
        result['left down'] = dict(probe.report)
        result['states'].append(controller.get_state(executor, TIMEOUT))
        result['transitions'] = list(probe.transitions)
    finally:
        result['codes'] = {key: process.stop(signal.SIGINT) for key, process in processes.items()}
        result['logs'] = {key: process.stderr() for key, process in processes.items()}
        for process in processes.values():
            process.close()
        executor.remove_node(probe)
        probe.destroy_node()
    return result


@pytest.fixture(scope='module')
def recovering(context, tmp_path_factory):
    return _run(context, tmp_path_factory.mktemp('recovery'), True)


@pytest.fixture(scope='module')
def not_recovering(context, tmp_path_factory):
    return _run(context, tmp_path_factory.mktemp('no_recovery'), False)


@pytest.mark.parametrize('run', ['recovering', 'not_recovering'])
def test_a_stale_sensor_faults_the_controller_through_error_processing(request, run):
    result = request.getfixturevalue(run)
    goals = [goal for _, goal in result['transitions']]
    assert goals[:7] == UP + FAULT, result['transitions']
    log = result['logs']['/leg_a', 'hybrid_controller']
    assert 'no fresh measured_displacement for more than 0.5 s' in log
    assert 'error processing from' in log


def test_the_supervisor_brings_the_leg_back_once_and_only_once(recovering):
    result = recovering
    # Brought back from unconfigured; the second fault is past the retry limit.
    goals = [goal for _, goal in result['transitions']]
    assert goals == UP + FAULT + UP + FAULT, result['transitions']
    assert result['states'] == ['active', 'unconfigured']
    assert result['after recovery']['/leg_a recoveries'] == '1'
    # The second fault's input is the one that went stale first: with the sensor stopped, a
    # stalled machine can starve the compensator as long.
    assert re.fullmatch(r'down: /leg_a/(measured_displacement|feedforward_voltage) fresh again; '
                        r'retry limit of 1 reached', result['left down']['/leg_a state'])
    assert result['left down']['/leg_a recoveries'] == '1'
    assert result['left down']['message'] == 'legs down: /leg_a'
    assert 'recovered, every supervised node active' in result['logs'][
        '/platform', 'platform_supervisor']


def test_with_recovery_off_the_leg_stays_down(not_recovering):
    result = not_recovering
    assert result['states'] == ['unconfigured']
    assert [goal for _, goal in result['transitions']] == UP + FAULT
    assert result['left down']['/leg_a state'] == f'down: {INPUT} fresh again; recovery off'
    assert result['left down']['/leg_a recoveries'] == '0'
    assert 'no fresh measured_displacement' in result['left down']['/leg_a last fault']


@pytest.mark.parametrize('run', ['recovering', 'not_recovering'])
def test_every_process_ends_cleanly(request, run):
    result = request.getfixturevalue(run)
    assert all(code == 0 for code in result['codes'].values()), (result['codes'],
                                                                 result['logs'])
