"""
The platform supervisor's judgement of faults, in this process, from the health reports it reads.

The reports are handed to it as ``/diagnostics`` would, and the arrival of the
watched input at given steady times; the recovery between processes is in
``test/integration/test_platform_recovery.py``.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hvi_ros.nodes import platform_supervisor
from hvi_ros.nodes.platform_supervisor import PlatformSupervisor
from hvi_ros.ros.health import ERROR, OK, WARN
from hvi_ros.ros.parameters import ParameterError
import pytest
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)
CONTROLLER = '/leg_x/hybrid_controller'
INPUT = '/leg_x/measured_displacement'
MS = 1_000_000


def _report(faults, stale_input, name=CONTROLLER):
    values = {'lifecycle state': 'unconfigured', 'faults': str(faults),
              'stale input': stale_input}
    return DiagnosticArray(status=[DiagnosticStatus(
        name=name, message='unconfigured after a fault: something',
        values=[KeyValue(key=key, value=value) for key, value in values.items()])])


@pytest.fixture
def supervisor(make_node):
    def make(**values):
        return make_node(PlatformSupervisor, legs=['/leg_x'], diagnostics_period_s=0.0,
                         fresh_for_s=0.5, input_timeout_s=0.1, **values)
    return make


def _watched(node):
    return [subscription.topic_name for subscription in node.subscriptions
            if subscription.topic_name != '/diagnostics']


def _arrivals(node, monkeypatch, times_ms):
    for time_ms in times_ms:
        monkeypatch.setattr(platform_supervisor.time, 'monotonic_ns', lambda: time_ms * MS)
        node._on_input(node._legs[0])
    monkeypatch.setattr(platform_supervisor.time, 'monotonic_ns', lambda: times_ms[-1] * MS)
    node._tick()


def test_a_leg_without_a_fault_is_up(supervisor):
    node = supervisor()
    level, message, items = node._health()
    assert (level, message, items['/leg_x state']) == (OK, 'every leg up', 'up')
    # Reports of other nodes, and of a node that never faulted, change nothing.
    node._on_diagnostics(_report(3, INPUT, name='/leg_y/hybrid_controller'))
    node._on_diagnostics(_report(0, 'none'))
    assert node._health()[0] == OK


def test_a_fault_that_is_no_staleness_leaves_the_leg_down_unwatched(supervisor):
    node = supervisor(recover=True)
    node._on_diagnostics(_report(1, 'none'))
    level, message, items = node._health()
    assert (level, message) == (ERROR, 'legs down: /leg_x')
    assert items['/leg_x state'] == 'down: not a staleness fault: left down'
    assert items['/leg_x last fault'] == f'{CONTROLLER}: unconfigured after a fault: something'
    assert _watched(node) == []


def test_a_staleness_fault_watches_its_input_and_a_repeated_report_is_no_new_fault(
        supervisor, monkeypatch):
    node = supervisor(recover=True)
    node._on_diagnostics(_report(1, 'measured_displacement'))
    level, _, items = node._health()
    assert (level, items['/leg_x state']) == (WARN, f'down: waiting for a fresh {INPUT}')
    assert _watched(node) == [INPUT]
    # Arrivals 0.2 s apart are no fresh input: the gap is over input_timeout_s.
    _arrivals(node, monkeypatch, range(0, 2000, 200))
    assert node._legs[0].state == 'down'
    _arrivals(node, monkeypatch, range(2000, 2600, 10))
    assert node._legs[0].state == 'recovering'
    assert node._health()[2]['/leg_x recoveries'] == 1
    node._legs[0].state = 'up'
    node._on_diagnostics(_report(1, 'measured_displacement'))  # sent before the recovery
    assert node._legs[0].state == 'up'


@pytest.mark.parametrize('values, why', [
    ({'recover': False}, f'{INPUT} fresh again; recovery off'),
    ({'recover': True, 'max_recoveries': 0}, f'{INPUT} fresh again; retry limit of 0 reached'),
])
def test_a_fresh_input_is_not_recovered_with_recovery_off_or_past_the_limit(
        supervisor, monkeypatch, values, why):
    node = supervisor(**values)
    node._on_diagnostics(_report(1, 'measured_displacement'))
    _arrivals(node, monkeypatch, range(0, 600, 10))
    level, _, items = node._health()
    assert (level, items['/leg_x state'], items['/leg_x recoveries']) == (
        ERROR, f'down: {why}', 0)


def test_refused_values_end_the_start_with_the_reason(make_node):
    with pytest.raises(ParameterError, match='input_timeout_s must be > 0'):
        make_node(PlatformSupervisor, input_timeout_s=0.0)
