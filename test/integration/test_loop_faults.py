"""
Loop faults of the running graph: found, reported, latched, released; no false alarms.

The five nodes run as processes over DDS (in lockstep at 10 kHz of simulated time, in one
process, and in real time at 500, 1000 and 2000 Hz, one process each); a recorder in this
process collects the loop's topics and ``/diagnostics`` and calls the controller's
services. A loop gain four times what the gains were checked for (the controller's k_v a
quarter of the stack's: a limit cycle from rail to rail) and the same under a slew limit
(a limit cycle that never reaches a rail) must each be an ERROR within 0.5 s of simulated
time of its onset and latch the drive on the feedforward; ``~/reset`` after k_v is fixed
releases it. The default loop, on the paper's sine or on fast steps, must raise none in
lockstep; in real time with the defaults (the test's frequency and the integral gain
follow the rate) none either, unless the sample clock reported beforehand that the machine
did not hold the rate (more than DEADLINE_ERROR of its deadlines missed): a loop run that
far below its rate can oscillate indeed. No wall-clock time is asserted.

ROS domain: this module's own (see ``ros_test_env``); discovery stays on this host.
"""

import re
import signal

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.ros.graph_processes import GRAPH_NODES, NodeProcess, ros_environment, start_graph
from hvi_ros.ros.sample_loop import DEADLINE_ERROR
from hvi_ros.ros.topic_capture import spin_until, TopicRecorder
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_test_env import module_domain_id, scaled
from std_srvs.srv import Trigger

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(120.0)
RATE = 10_000.0
SAMPLES = 5000
BAND, V_MIN, V_MAX = 5.0, 0.0, 150.0
K_V, Y0 = CALIBRATED_HYSTERESIS.k_v, CALIBRATED_HYSTERESIS.y0
TOPICS = ('drive_voltage', 'displacement_setpoint', 'feedforward_voltage',
          'measured_displacement')
CONTROLLER = '/hybrid_controller'
LOCKSTEP = {
    # The controller's model k_v a quarter of the stack's: its error in volts, and so its loop
    # gain, four times what the gains were checked for (a misidentified stage).
    'unstable': {'hybrid_controller': {'k_v': K_V / 4.0}},
    'small_cycle': {'hybrid_controller': {'k_v': K_V / 4.0, 'max_slew_rate': 1e5}},
    'sine': {},
    'steps': {'reference_generator': {'kind': 'steps'}},
}


class Observer(TopicRecorder):
    """Records the loop and the controller's health, and calls its services."""

    def __init__(self, **kwargs):
        super().__init__('loop_fault_observer', **kwargs)
        self.loop = {topic: self.record(topic) for topic in TOPICS}
        self.reports = []
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)

    def _on_diagnostics(self, msg):
        self.reports += [(len(self.loop['drive_voltage']), status.level,
                          {item.key: item.value for item in status.values}, status.message)
                         for status in msg.status if status.name == CONTROLLER]

    def call(self, executor, kind, service, request):
        client = self.create_client(kind, f'{CONTROLLER}/{service}')
        try:
            assert spin_until(executor, client.service_is_ready, TIMEOUT), service
            future = client.call_async(request)
            assert spin_until(executor, future.done, TIMEOUT), service
            return future.result()
        finally:
            self.destroy_client(client)


def _logs(processes):
    return '\n'.join(f'--- {name} (exit {process.returncode})\n{process.stderr()[-1500:]}'
                     for name, process in processes.items())


def _run(context, processes, scenario=None, samples=SAMPLES):
    observer = Observer(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(observer)
    drive = observer.loop['drive_voltage']
    result = {}
    try:
        def alive():
            return all(process.returncode is None for process in processes.values())

        def run_to(count):
            assert spin_until(executor, lambda: not alive() or len(drive) >= count, TIMEOUT)
            assert alive(), _logs(processes)

        assert spin_until(executor, lambda: not alive() or all(
            observer.publisher_count(topic) >= 1 for topic in TOPICS), TIMEOUT), \
            _logs(processes)
        # Last, as the lockstep plant waits for it before sample 0: nothing is missed.
        observer.record('displacement')
        run_to(samples)
        if scenario is not None:
            scenario(observer, executor, run_to, result)
    finally:
        # The controller first, as a launch's Ctrl-C parks it at once: a loop whose plant is
        # gone before its controller is a broken loop, and saturates indeed.
        codes = {name: process.stop(signal.SIGINT)
                 for name, process in reversed(list(processes.items()))}
        logs = {name: process.stderr() for name, process in processes.items()}
        for process in set(processes.values()):
            process.close()
        executor.remove_node(observer)
        observer.destroy_node()
    count = min(len(values) for values in observer.loop.values())  # samples with every topic
    loop = {topic: np.array(values[:count]) for topic, values in observer.loop.items()}
    return {'loop': loop, 'reports': observer.reports, 'codes': codes, 'logs': logs, **result}


def _fix_and_reset(observer, executor, run_to, result):
    """Set the stack's k_v, release the fault, and run on."""
    request = SetParameters.Request(
        parameters=[Parameter('k_v', value=K_V).to_parameter_msg()])
    assert observer.call(executor, SetParameters, 'set_parameters', request).results[0].successful
    result['reset'] = observer.call(executor, Trigger, 'reset', Trigger.Request())
    result['reset_at'] = len(observer.loop['drive_voltage'])
    run_to(result['reset_at'] + SAMPLES)


def _lockstep(context, case, scenario=None):
    parameters = {node: dict(values) for node, values in LOCKSTEP[case].items()}
    parameters.setdefault('plant_simulator', {})['expected_displacement_subscribers'] = 2
    processes = start_graph(ros_environment(DOMAIN_ID), parameters=parameters,
                            one_process=True)
    return case, _run(context, processes, scenario)


@pytest.fixture(scope='module', params=['unstable', 'small_cycle'])
def faulty(request, context):
    return _lockstep(context, request.param, _fix_and_reset)


@pytest.fixture(scope='module', params=['sine', 'steps'])
def healthy(request, context):
    return _lockstep(context, request.param)


def _errors(loop, k_v=K_V):
    """Return the error the controller acts on, in volts of its model ``k_v``."""
    return (loop['displacement_setpoint'] - loop['measured_displacement']) / k_v


def _faults(run):
    return [(at, level, values) for at, level, values, _ in run['reports']
            if 'loop fault' in values]


def test_faults_are_errors_within_half_a_second_and_latch_the_feedforward(faulty):
    case, run = faulty
    faults = _faults(run)
    assert faults, run['logs']['hybrid_controller'][-2000:]
    _, level, values = faults[0]
    assert level == DiagnosticStatus.ERROR
    assert values['loop fault'].startswith('limit cycle')
    found, onset = int(values['fault found at sample']), int(values['fault onset sample'])
    assert 0.0 <= float(values['fault found after [s]']) <= 0.5
    # The onset seen in the recorded loop: the first error beyond the band.
    loop = run['loop']
    errors = _errors(loop, LOCKSTEP[case]['hybrid_controller']['k_v'])
    drive = loop['drive_voltage']
    beyond = np.flatnonzero(np.abs(errors) > BAND)
    print(f'{case}: {values["loop fault"]}; onset {onset}, found {found}, first beyond the '
          f'band {beyond[0]}')
    assert beyond[0] <= onset <= found <= beyond[0] + 0.5 * RATE
    # Latched: the drive goes to the compensator's voltage and stays on it.
    end = run['reset_at'] - 50
    feedforward = loop['feedforward_voltage']
    assert found + 100 < end
    np.testing.assert_array_equal(drive[found + 20:end], feedforward[found + 20:end])
    log = run['logs']['hybrid_controller']
    assert log.count('fault: ') == 1, log[-3000:]
    assert all(code == 0 for code in run['codes'].values()), run['codes']


def test_one_limit_cycle_goes_from_rail_to_rail_and_the_other_reaches_neither(faulty):
    case, run = faulty
    drive = run['loop']['drive_voltage'][:run['reset_at']]
    at_rails = (drive.min() == V_MIN, drive.max() == V_MAX)
    assert at_rails == ((True, True) if case == 'unstable' else (False, False))


def test_reset_releases_the_latch_and_the_fixed_loop_raises_no_new_fault(faulty):
    _, run = faulty
    assert run['reset'].success and 'released' in run['reset'].message, run['reset']
    drive, feedforward = run['loop']['drive_voltage'], run['loop']['feedforward_voltage']
    after = slice(run['reset_at'] + 50, drive.size)
    assert np.any(drive[after] != feedforward[after])
    errors = _errors(run['loop'])[run['reset_at'] + 2000:]
    assert np.max(np.abs(errors)) < 1.0
    later = [(level, values) for at, level, values, _ in run['reports']
             if at > run['reset_at'] + 50]
    assert later and all(level == DiagnosticStatus.OK and 'loop fault' not in values
                         for level, values in later)
    assert run['logs']['hybrid_controller'].count('fault: ') == 1


def test_the_default_loop_raises_no_fault_on_the_sine_nor_on_fast_steps(healthy):
    _, run = healthy
    assert not _faults(run) and 'fault' not in run['logs']['hybrid_controller']
    assert run['loop']['drive_voltage'].size >= SAMPLES - 10
    assert all(level == DiagnosticStatus.OK for _, level, _, _ in run['reports'])


@pytest.mark.parametrize('rate', [500.0, 1000.0, 2000.0])
def test_real_time_at_scaled_rates_raises_no_loop_fault(context, rate):
    shared = {'time_mode': 'realtime', 'sample_rate_hz': rate, 'diagnostics_period_s': 0.5}
    # The defaults otherwise: the test's frequency and the integral gain follow the rate.
    parameters = {node: dict(shared) for node in GRAPH_NODES}
    env = ros_environment(DOMAIN_ID)
    processes = {node: NodeProcess(node, env, parameters=values)
                 for node, values in parameters.items()}
    run = _run(context, processes, samples=int(3 * rate))  # three seconds of samples
    shares = [int(match.group(1)) / 100 for *_, message in run['reports']
              for match in [re.search(r'(\d+)% of deadlines missed', message)] if match]
    log = run['logs']['hybrid_controller']
    print(f'{rate:g} Hz: deadlines missed per report {shares}; loop fault: '
          f'{"fault: " in log}')
    if 'fault: ' in log:
        # A loop run far slower than its rate may oscillate indeed: that is no false alarm.
        # The first report that shows the fault (or the last, if it came before any).
        first = next((k for k, (_, _, values, message) in enumerate(run['reports'])
                      if 'loop fault' in values or 'fault: ' in message),
                     len(run['reports']) - 1)
        assert any(int(match.group(1)) / 100 > DEADLINE_ERROR
                   for *_, message in run['reports'][:first + 1]
                   for match in [re.search(r'(\d+)% of deadlines missed', message)] if match), \
            log[-2000:]
