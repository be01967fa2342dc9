"""
Three legs of the example platform together, as processes, without ``ros2 launch``.

The nodes of ``config/hvi_platform.yaml`` start as
``launch/hvi_platform.launch.py`` starts them
(:func:`hvi_ros.ros.platform_description.start_platform`: every leg's plant,
sensor, reference and supervised compensator and controller in its namespace,
in real time at 100 Hz, and one recorder for the platform), and this
process brings the supervised nodes up through their lifecycle services. Each
leg follows a sine of its own frequency. The tests check that the legs do
not cross-talk:

* each leg's displacement carries its own tone and, of the others' tones,
  less than a tenth of its own amplitude (a leg wired to another's topics
  would carry it whole); each rests where its own identified model puts it;
* deactivating one leg's controller parks that leg's drive at rest and
  leaves the other legs' motion as it was;
* one ``/diagnostics`` stream names every node of every leg;
* the one bag holds every leg's topics.
"""

from pathlib import Path
import signal

from diagnostic_msgs.msg import DiagnosticArray
from hvi_ros.bags import read_float64_topics
from hvi_ros.core.isolation import fit_tones
from hvi_ros.experiment.platform_legs import LEG_REFERENCES
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.lifecycle_client import bring_up, LifecycleClient
from hvi_ros.ros.platform_description import (
    LEG_TOPICS, load_platform, MANAGED_NODES, start_platform,
)
from hvi_ros.ros.qos import subscription_qos
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from ros_test_env import module_domain_id, scaled
from std_msgs.msg import Float64
import yaml

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(120.0)
CONFIG = load_platform(Path(__file__).resolve().parents[2] / 'config' / 'hvi_platform.yaml')
RATE = 100.0
WINDOW_SAMPLES = 500
PARKED = 'leg_b'


class Probe(Node):
    """Records every leg's displacement and drive with their time stamps, and /diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('platform_probe', **kwargs)
        self.phase = 'up'
        self.samples = {}
        self.diagnostics = set()
        for leg in CONFIG.legs:
            for topic in ('displacement', 'drive_voltage'):
                samples = self.samples.setdefault(leg.resolve(topic), [])
                # Stamped with the publication time, which a busy probe does not shift.
                self.create_subscription(
                    Float64, leg.resolve(topic),
                    lambda msg, info, samples=samples: samples.append(
                        (self.phase, info['source_timestamp'] * 1e-9, msg.data)),
                    subscription_qos('realtime'))
        self.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: self.diagnostics
                                 .update(status.name for status in msg.status), 100)

    def series(self, topic, phase):
        rows = [(t, value) for seen, t, value in self.samples[topic] if seen == phase]
        return np.array(rows).reshape(-1, 2)

    def count(self, topic, phase):
        return sum(1 for seen, _, _ in self.samples[topic] if seen == phase)


def _leg_file(leg):
    document = yaml.safe_load(leg.params_file.read_text())
    return {key.rsplit('/', 1)[-1]: section['ros__parameters']
            for key, section in document.items()}


@pytest.fixture(scope='module')
def record(context, tmp_path_factory):
    bag = tmp_path_factory.mktemp('platform') / 'bag'
    quick = {'diagnostics_period_s': 0.5}
    processes = start_platform(
        CONFIG, ros_environment(DOMAIN_ID), 'reference',
        parameters={executable: quick for executable in (
            'plant_simulator', 'displacement_sensor', 'reference_generator',
            *MANAGED_NODES)}, record=bag)
    probe = Probe(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    clients = {name: LifecycleClient(probe, name) for name in CONFIG.managed_nodes()}
    result = {}

    def alive():
        return all(process.returncode is None for process in processes.values())

    def collect(phase, topics):
        probe.phase = phase
        assert spin_until(executor, lambda: not alive() or all(
            probe.count(topic, phase) >= WINDOW_SAMPLES for topic in topics), TIMEOUT)
        assert alive()

    try:
        bring_up(list(clients.values()), executor, TIMEOUT)
        displacements = [leg.resolve('displacement') for leg in CONFIG.legs]
        collect('settling', displacements[:1])
        collect('all legs', displacements)
        parked = next(leg for leg in CONFIG.legs if leg.name == PARKED)
        probe.phase = 'parking'
        result['parked'] = clients[parked.resolve('hybrid_controller')].change_state(
            executor, 'deactivate', TIMEOUT)
        # The last samples of the ramp may still be in flight when the service answers.
        drive = probe.samples[parked.resolve('drive_voltage')]
        assert spin_until(executor, lambda: drive[-1][2] == 75.0, TIMEOUT), drive[-3:]
        collect('one leg parked', [topic for topic in displacements
                                   if topic != parked.resolve('displacement')])
        result['names'] = set(probe.diagnostics)
    finally:
        result['codes'] = {key: process.stop(signal.SIGINT) for key, process in processes.items()}
        result['logs'] = {key: process.stderr() for key, process in processes.items()}
        for process in processes.values():
            process.close()
        executor.remove_node(probe)
        probe.destroy_node()
    result['probe'] = probe
    result['bag'] = read_float64_topics(bag, CONFIG.recorder_topics('reference'))
    yield result


def _fit(record, leg, phase):
    """Return a leg's mean displacement and the amplitude of every leg's tone in it."""
    series = record['probe'].series(leg.resolve('displacement'), phase)
    own = LEG_REFERENCES[leg.name][0]
    others = [LEG_REFERENCES[other.name][0] for other in CONFIG.legs if other != leg]
    # The leg's own harmonics (hysteresis) are fitted too, so they do not leak.
    offset, phasors = fit_tones(series[:, 0], series[:, 1], [own, 2 * own, 3 * own, *others])
    amplitudes = np.abs(phasors)
    names = [other.name for other in CONFIG.legs if other != leg]
    return offset, {leg.name: amplitudes[0], **dict(zip(names, amplitudes[3:]))}


@pytest.mark.parametrize('leg', CONFIG.legs, ids=lambda leg: leg.name)
def test_each_leg_moves_at_its_own_frequency_only(record, leg):
    # A leg wired to another's topics would carry that leg's tone at its full
    # size; what a leg shows at the others' frequencies is its own tracking
    # error, a few percent on a loaded machine.
    _, tones = _fit(record, leg, 'all legs')
    own = LEG_REFERENCES[leg.name][1]
    assert tones[leg.name] == pytest.approx(own, rel=0.2)
    for other, amplitude in tones.items():
        if other != leg.name:
            assert amplitude < 0.1 * own, (other, tones)


@pytest.mark.parametrize('leg', CONFIG.legs, ids=lambda leg: leg.name)
def test_each_leg_rests_where_its_own_model_puts_it(record, leg):
    offset, _ = _fit(record, leg, 'all legs')
    model = _leg_file(leg)['feedforward_compensator']
    # The legs' rest positions differ by 0.4 um and more; each is its own.
    assert offset == pytest.approx(model['k_v'] * 75.0 + model['y0'], abs=0.15e-6)


def test_parking_one_leg_leaves_the_others_moving(record):
    assert record['parked']
    probe = record['probe']
    for leg in CONFIG.legs:
        drive = probe.series(leg.resolve('drive_voltage'), 'one leg parked')
        if leg.name == PARKED:
            ramp = probe.series(leg.resolve('drive_voltage'), 'parking')
            assert ramp[-1, 1] == 75.0 and drive.size == 0
            assert np.all(np.abs(np.diff(ramp[:, 1])) <= 1000.0 / RATE + 1e-9)
            # Parked, the leg stands still (creep aside) while the others move. The
            # window's first half is left out: a plant process that lags its
            # controller under load is still finishing the ramp when the window opens.
            still = probe.series(leg.resolve('displacement'), 'one leg parked')[:, 1]
            assert np.ptp(still[still.size // 2:]) < 0.05 * LEG_REFERENCES[leg.name][1]
        else:
            assert len(drive) >= 0.9 * WINDOW_SAMPLES
            before = _fit(record, leg, 'all legs')[1][leg.name]
            after = _fit(record, leg, 'one leg parked')[1][leg.name]
            assert after == pytest.approx(before, rel=0.1)


def test_one_diagnostics_stream_names_every_node_of_every_leg(record):
    expected = {leg.resolve(name) for leg in CONFIG.legs for name in (
        'plant_simulator', 'displacement_sensor', 'reference_generator',
        'feedforward_compensator', 'hybrid_controller')}
    assert expected <= record['names']


def test_one_bag_holds_every_leg(record):
    topics = record['bag']
    for leg in CONFIG.legs:
        for name in LEG_TOPICS:
            assert topics[leg.resolve(name)].values.size > WINDOW_SAMPLES, leg.resolve(name)


def test_every_process_ends_cleanly(record):
    assert record['codes'] == dict.fromkeys(record['codes'], 0), record['logs']
    for key, log in record['logs'].items():
        assert 'Traceback' not in log, f'{key}:\n{log}'
