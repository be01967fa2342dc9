"""
Round trip: simulate, record with bag_recorder over DDS, identify from the bag.

The plant is the pure Bouc-Wen stack (no creep, a mode far above the drive)
with known parameters, measured by the sensor with 20 nm of white noise; the
graph runs in lockstep, each node its own process, recorded by the
``bag_recorder`` node. Identified from the bag, the parameters must come back
close to the truth and the model output must fit the data to the noise
level.
"""

from hvi_ros.bags.identify_bag import identify_bag
from hvi_ros.core.presets import CALIBRATED_HYSTERESIS
from hvi_ros.experiment.graph import record_lockstep_run
from hvi_ros.ros.graph_processes import ros_environment
import numpy as np
import pytest
from ros_test_env import module_domain_id

DOMAIN_ID = module_domain_id(__file__)
NOISE = 20e-9
STEPS = 2000
NOMINAL_K_V = 0.25e-6


def _in_micrometres(params):
    shape = 1e-6 ** (params.n - 1.0)
    return np.array([params.k_v * 1e6, params.A * 1e6, params.beta * shape,
                     params.gamma * shape, params.n])


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    bag = str(tmp_path_factory.mktemp('round_trip') / 'identification')
    env = ros_environment(DOMAIN_ID)
    plant = {'initial_voltage': 2.0, 'creep_gain': 0.0, 'natural_frequency_hz': 1e5,
             'damping_ratio': 0.7}
    # A 10 Hz sine from 2 V to 130 V, as an open-loop drive through the graph.
    reference = {'kind': 'sine', 'amplitude_m': NOMINAL_K_V * 64.0,
                 'offset_m': NOMINAL_K_V * 66.0, 'frequency_hz': 10.0, 'phase_rad': -np.pi / 2}
    record_lockstep_run(env, bag, STEPS, {
        'plant_simulator': plant,
        'displacement_sensor': {'noise_rms_m': NOISE, 'resolution_m': 0.0,
                                'bandwidth_hz': float('inf')},
        'reference_generator': reference,
        'hybrid_controller': {'mode': 'open_loop', 'k_v': NOMINAL_K_V, 'y0': 0.0,
                              'initial_voltage': 2.0},
    }, nodes=('plant_simulator', 'displacement_sensor', 'reference_generator',
              'hybrid_controller'), say=lambda line: None, label='round trip')
    return identify_bag(bag, align='sequence')


def test_every_sample_was_recorded_and_paired(identified):
    # Every drive but the last has the output it leads to, the next sample's.
    assert identified.n_samples == STEPS - 1


def test_parameters_come_back_close_to_the_truth(identified):
    found = _in_micrometres(identified.report.result.params)
    truth = _in_micrometres(CALIBRATED_HYSTERESIS)
    # k_v and A are well determined; beta, gamma and n trade off against
    # each other (Bouc-Wen parameters are not always unique), so they get a
    # wider band and the output fit below is the sharper test.
    np.testing.assert_allclose(found[:2], truth[:2], rtol=0.01)
    np.testing.assert_allclose(found[2:], truth[2:], rtol=0.15)


def test_model_fits_the_recording_to_the_noise_level(identified):
    assert identified.report.result.rms_error_m < 1.2 * NOISE
