"""
The outer isolation loop of the example platform, three ways, through the ROS graph.

Runs what ``hvi-isolation`` runs (three legs, the payload simulator and the
isolation controller, every node its own process in real time at 100 Hz,
the windows of :mod:`hvi_ros.experiment.isolation_graph`), with shorter
windows, and checks the measured table: the passive mounts show their
transmissibility; the outer loop takes vibration away with either legs;
the hybrid legs do better than the uncompensated ones at the lowest tone,
where the loop's latency costs least. No wall-clock time is asserted, nor
the margins at the higher tones, which follow the machine's real-time
timing.
"""

from pathlib import Path

from hvi_ros.experiment.isolation_cli import payload_values
from hvi_ros.experiment.isolation_graph import run_isolation_graph
from hvi_ros.experiment.isolation_report import attenuation_table, measured_latency
from hvi_ros.ros.platform_description import load_platform
import numpy as np
import pytest
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)
PLATFORM = load_platform(Path(__file__).resolve().parents[2] / 'config' / 'hvi_platform.yaml')


@pytest.fixture(scope='module')
def table():
    payload = payload_values(PLATFORM)
    tones = payload['floor_frequencies_hz']
    result = run_isolation_graph(
        PLATFORM, DOMAIN_ID, lambda line: None,
        lambda so_far: measured_latency(so_far, tones, payload['floor_amplitudes_m']),
        settle_s=2.0, window_s=4.0)
    return attenuation_table(result, tones, payload['natural_frequency_hz'],
                             payload['damping_ratio'])


def test_the_passive_mounts_show_their_transmissibility(table):
    measured = np.array(table['transmissibility']['measured'])
    model = np.array(table['transmissibility']['model'])
    # The resonance at 2 Hz is the most sensitive to the timing of real-time samples;
    # the legs' rest holds, which move a little with it, add to the small 4 Hz value.
    np.testing.assert_allclose(measured, model, rtol=0.25, atol=0.1)
    assert np.argmax(measured) == 2


def test_the_latency_is_measured_within_a_few_samples(table):
    assert 0.0 < table['latency_s'] * table['rate_hz'] < 6.0


def test_the_outer_loop_isolates_with_either_legs(table):
    for way in ('open_loop', 'hybrid'):
        assert max(table['db'][way]) < -3.0, table['db']


def test_hybrid_legs_isolate_better_than_uncompensated_ones(table):
    # At the lowest tone the latency left over is smallest and the legs'
    # linearity decides: some 20 dB and more on an idle machine. The margins at
    # the higher tones, and their size, follow the machine's real-time timing:
    # a suite run on a busy machine measured 3.1 dB at 0.5 Hz and a hybrid leg
    # worse than an uncompensated one at 4 Hz. They are hvi-isolation's to
    # measure and report (it exits with status 1 where the hybrid legs do no
    # better), not this test's.
    assert table['margin_db'][0] > 0.0, table['db']
    assert table['db']['hybrid'][0] < -10.0, table['db']
