"""
Tests of the bag recorder and bag player nodes, run as processes over DDS.

Each node runs as its own process (``python -m hvi_ros.nodes.<name>``); a
probe node in this process publishes what the recorder records and
receives what the player plays. Everything runs in a ROS domain of its own
(this module's own, on this host only),
and the bags are real rosbag2 bags in a temporary folder, read back with
:func:`hvi_ros.bags.read_float64_topics` or written with
:class:`hvi_ros.bags.Float64BagWriter`.
"""

import signal

from hvi_ros.bags import Float64BagWriter, read_float64_topics
from hvi_ros.ros.executors import EXECUTORS
from hvi_ros.ros.graph_processes import ros_environment
from hvi_ros.ros.topic_capture import spin_until
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy,
)
from ros_test_env import module_domain_id, scaled
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
import yaml

DOMAIN_ID = module_domain_id(__file__)
TIMEOUT = scaled(60.0)
COUNT = 500
AFTER_DISCOVERY = {'wait_for_subscribers': 1, 'start_delay_s': 0.5}
"""Player parameters that let this process's subscriptions match the player before it plays."""
# The probe's publishers keep every message, so that nothing is lost for
# a recorder that lags on a busy machine; its subscriptions hold a whole bag.
# The player publishes with the loop's profile, whose 100-message history
# bounds what a lagging reader can recover: it plays at about 2000 messages/s.
PROBE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4 * COUNT,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Transient local: messages sent before this end matched the player are not lost.
LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20 * COUNT,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def env():
    return ros_environment(DOMAIN_ID)


class Probe:
    """A node in this process that publishes and receives, and its executor."""

    def __init__(self, context, namespace=''):
        self.node = rclpy.create_node('bag_probe', namespace=namespace, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.received = {}

    def publisher(self, topic, kind=Float64):
        return self.node.create_publisher(kind, topic, PROBE_QOS)

    def listen(self, topic, kind=Float64):
        values = self.received.setdefault(topic, [])
        if kind is Clock:
            def keep(msg):
                values.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)
        else:
            def keep(msg):
                values.append(msg.data)
        self.node.create_subscription(kind, topic, keep, LISTEN_QOS)
        return values

    def spin_until(self, condition, timeout=TIMEOUT):
        return spin_until(self.executor, condition, timeout)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def probe(context):
    probe = Probe(context)
    yield probe
    probe.close()


def wait_matched(probe, publishers, process):
    assert probe.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers)
                            or process.returncode is not None), process.stderr()
    assert process.returncode is None, process.stderr()


def publish_pairs(publishers, count, clock=None, dt_ns=1_000_000, first=0):
    """Publish sample k as ``first + k`` on one topic and ``-first - k - 1`` on the other."""
    one, other = publishers
    message = Clock()
    for k in range(count):
        if clock is not None:
            message.clock.sec, message.clock.nanosec = divmod(k * dt_ns, 1_000_000_000)
            clock.publish(message)
        one.publish(Float64(data=float(first + k)))
        other.publish(Float64(data=float(-first - k - 1)))
    for publisher in publishers:
        assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT))


def set_parameter(probe, node, name, value):
    client = probe.node.create_client(SetParameters, f'{node}/set_parameters')
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert probe.spin_until(future.done), f'{node} did not answer'
    probe.node.destroy_client(client)
    return future.result().results[0]


def assert_clean_exit(process, code, sig):
    assert process.stop(sig, timeout=TIMEOUT) == code, process.stderr()
    assert 'Traceback' not in process.stderr()


def test_recorders_keep_every_message_until_stopped(tmp_path, env, context, probe, start_process):
    # Three recorders in the root namespace and one in /ns record at once.
    cases = [('mcap', signal.SIGINT, ''), ('sqlite3', signal.SIGINT, ''),
             ('sqlite3', signal.SIGTERM, ''), ('mcap', signal.SIGINT, '/ns')]
    bags = [tmp_path / f'{storage}_{sig.name}{namespace.replace("/", "_")}'
            for storage, sig, namespace in cases]
    recorders = [start_process('bag_recorder', env, namespace=namespace, parameters={
        'output': str(bag), 'storage': storage, 'topics': ['a', 'b']})
        for bag, (storage, _, namespace) in zip(bags, cases)]
    inside = Probe(context, namespace='/ns')
    try:
        root = [probe.publisher('a'), probe.publisher('b')]
        nested = [inside.publisher('a'), inside.publisher('b')]
        assert probe.spin_until(lambda: all(p.get_subscription_count() >= 3 for p in root)
                                and all(p.get_subscription_count() >= 1 for p in nested))
        publish_pairs(root, COUNT)
        publish_pairs(nested, COUNT, first=COUNT)
    finally:
        inside.close()

    for recorder, bag, (storage, sig, namespace) in zip(recorders, bags, cases):
        assert_clean_exit(recorder, 0, sig)
        assert (bag / 'metadata.yaml').is_file()
        assert (bag / f'{bag.name}.{"mcap" if storage == "mcap" else "db3"}').is_file()
        topics = [f'{namespace}/a', f'{namespace}/b']
        series = read_float64_topics(bag, topics)
        assert {item.topic for item in series.values()} == set(topics)
        first = COUNT if namespace else 0
        values = np.arange(first, first + COUNT)
        np.testing.assert_array_equal(series[topics[0]].values, values)
        np.testing.assert_array_equal(series[topics[1]].values, -values - 1.0)
        for item in series.values():
            assert np.all(np.diff(item.t_ns) >= 0)


def test_recorder_stamps_simulated_time_of_each_sample(tmp_path, env, probe, start_process):
    dt_ns = 100_000
    bag = tmp_path / 'bag'
    recorder = start_process('bag_recorder', env, parameters={
        'output': str(bag), 'storage': 'mcap', 'topics': ['a', 'b'], 'use_sim_time': True})
    publishers = [probe.publisher('a'), probe.publisher('b')]
    clock = probe.publisher('/clock', Clock)
    wait_matched(probe, publishers + [clock], recorder)
    publish_pairs(publishers, COUNT, clock=clock, dt_ns=dt_ns)
    # The stamps cannot switch to ROS time halfway.
    assert not set_parameter(probe, '/bag_recorder', 'use_sim_time', False).successful

    assert_clean_exit(recorder, 0, signal.SIGTERM)
    series = read_float64_topics(bag, ['a', 'b'])
    # Sample k was published after clock k and before clock k + 1.
    for item in series.values():
        np.testing.assert_array_equal(item.t_ns, np.arange(COUNT) * dt_ns)


def test_recorder_stops_after_messages(tmp_path, env, probe, start_process):
    bag = tmp_path / 'bag'
    recorder = start_process('bag_recorder', env, parameters={
        'output': str(bag), 'storage': 'sqlite3', 'topics': ['a', 'b'],
        'stop_after_messages': 100, 'stop_topic': 'b'})
    a, b = probe.publisher('a'), probe.publisher('b')
    wait_matched(probe, [a, b], recorder)
    # Everything on a has reached the recorder before b starts.
    for k in range(300):
        a.publish(Float64(data=float(k)))
    assert a.wait_for_all_acked(Duration(seconds=TIMEOUT))
    for k in range(300):
        b.publish(Float64(data=float(-k - 1)))

    assert recorder.wait(TIMEOUT) == 0, recorder.stderr()
    series = read_float64_topics(bag, ['a', 'b'])
    np.testing.assert_array_equal(series['b'].values, -np.arange(100) - 1.0)
    np.testing.assert_array_equal(series['a'].values, np.arange(300))


def test_recorder_subscribes_last_topic_once_the_others_have_publishers(tmp_path, env, probe,
                                                                        start_process):
    bag = tmp_path / 'bag'
    recorder = start_process('bag_recorder', env, parameters={
        'output': str(bag), 'topics': ['a', 'b'], 'subscribe_last': 'b'})
    b = probe.publisher('b')
    assert probe.spin_until(lambda: 'recording' in recorder.stderr()), recorder.stderr()
    probe.spin_until(lambda: False, 1.0)
    assert b.get_subscription_count() == 0, recorder.stderr()
    a = probe.publisher('a')
    wait_matched(probe, [a, b], recorder)
    publish_pairs([a, b], COUNT)

    assert_clean_exit(recorder, 0, signal.SIGINT)
    series = read_float64_topics(bag, ['a', 'b'])
    np.testing.assert_array_equal(series['b'].values, -np.arange(COUNT) - 1.0)


def as_rosbag2_writes_it(profile):
    """Return an rclpy QoS profile as rosbag2 of Jazzy writes it in metadata.yaml."""
    def duration(value):
        sec, nsec = divmod(value.nanoseconds, 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}
    return {'history': profile.history.name.lower(), 'depth': profile.depth,
            'reliability': profile.reliability.name.lower(),
            'durability': profile.durability.name.lower(),
            'deadline': duration(profile.deadline), 'lifespan': duration(profile.lifespan),
            'liveliness': profile.liveliness.name.lower(),
            'liveliness_lease_duration': duration(profile.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': profile.avoid_ros_namespace_conventions}


def test_recorder_writes_the_qos_its_publishers_offered(tmp_path, env, probe, start_process):
    # Topics of their own: a recorder of another test that is still known to
    # the graph cannot stand in for this one.
    bag = tmp_path / 'bag'
    recorder = start_process('bag_recorder', env, parameters={
        'output': str(bag), 'topics': ['qos_a', 'qos_b'], 'qos': 'best_effort'})
    latched = probe.publisher('qos_a')
    sensor = probe.node.create_publisher(Float64, 'qos_b', qos_profile_sensor_data)
    wait_matched(probe, [latched, sensor], recorder)
    for k in range(10):
        latched.publish(Float64(data=float(k)))
        sensor.publish(Float64(data=float(k)))
    assert latched.wait_for_all_acked(Duration(seconds=TIMEOUT))
    assert probe.spin_until(lambda: recorder.stderr().count('offered QoS of 1 publisher') == 2
                            or recorder.returncode is not None), recorder.stderr()
    # What this process sees of its own publishers on the graph, as the recorder does.
    seen = {topic: [as_rosbag2_writes_it(info.qos_profile)
                    for info in probe.node.get_publishers_info_by_topic(topic)]
            for topic in ('/qos_a', '/qos_b')}

    assert_clean_exit(recorder, 0, signal.SIGINT)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['ros_distro'] == 'jazzy'
    offered = {entry['topic_metadata']['name']: entry['topic_metadata']['offered_qos_profiles']
               for entry in info['topics_with_message_count']}
    assert offered == seen
    infinite = {'sec': 9223372036, 'nsec': 854775807}
    ((a,), (b,)) = offered['/qos_a'], offered['/qos_b']
    assert (a['reliability'], a['durability']) == ('reliable', 'transient_local')
    assert (b['reliability'], b['durability']) == ('best_effort', 'volatile')
    for profile in (a, b):
        assert profile['deadline'] == profile['lifespan'] == infinite
        assert profile['liveliness'] == 'automatic'


@pytest.fixture
def bag(tmp_path):
    """Write a bag of two topics over 1 s: a_k = k at 2k ms, b_k = -k - 1 at (2k + 1) ms."""
    path = tmp_path / 'played'
    stamps = np.arange(COUNT, dtype=np.int64) * 2_000_000 + 5_000_000_000
    with Float64BagWriter(path, ['a', 'b']) as writer:
        writer.write_many('a', stamps, np.arange(COUNT))
        writer.write_many('b', stamps + 1_000_000, -np.arange(COUNT) - 1.0)
    return {'path': path, 'a': stamps, 'b': stamps + 1_000_000}


@pytest.mark.parametrize('executor', EXECUTORS)
def test_player_plays_every_message_in_order_with_its_clock(bag, env, probe, start_process,
                                                            executor):
    a, b = probe.listen('a'), probe.listen('b')
    clock = probe.listen('/clock', Clock)
    player = start_process('bag_player', env, parameters={
        'bag_path': str(bag['path']), 'rate': 1.0, 'publish_clock': True,
        **AFTER_DISCOVERY, 'wait_for_subscribers': 2}, executor=executor)
    assert probe.spin_until(lambda: player.returncode is not None), player.stderr()
    probe.spin_until(lambda: len(a) == len(b) == COUNT, 5.0)
    assert player.returncode == 0, player.stderr()

    np.testing.assert_array_equal(a, np.arange(COUNT))
    np.testing.assert_array_equal(b, -np.arange(COUNT) - 1.0)
    # One clock per message time stamp, in time order.
    np.testing.assert_array_equal(clock, np.sort(np.concatenate([bag['a'], bag['b']])))


def test_player_waits_for_subscriptions_over_its_topics_in_all(bag, env, probe, start_process):
    # One of the two topics echoed and /clock published: one subscription is enough.
    a = probe.listen('a')
    player = start_process('bag_player', env, parameters={
        'bag_path': str(bag['path']), 'rate': 4.0, 'publish_clock': True,
        **AFTER_DISCOVERY})
    assert probe.spin_until(lambda: player.returncode is not None), player.stderr()
    probe.spin_until(lambda: len(a) == COUNT, 5.0)
    assert player.returncode == 0, player.stderr()
    np.testing.assert_array_equal(a, np.arange(COUNT))


def test_player_rate_scales_bag_time_per_clock_tick(bag, env, probe, start_process):
    fast, slow, clock_rate_hz = 2.5, 0.5, 40.0
    probe.listen('a')
    clock = probe.listen('/clock', Clock)
    player = start_process('bag_player', env, parameters={
        'bag_path': str(bag['path']), 'rate': fast, 'publish_clock': True,
        'clock_rate_hz': clock_rate_hz, 'topics': ['a'], **AFTER_DISCOVERY})
    assert probe.spin_until(lambda: len(clock) >= 4 or player.returncode is not None)
    assert set_parameter(probe, '/bag_player', 'rate', slow).successful
    assert probe.spin_until(lambda: player.returncode is not None), player.stderr()
    probe.spin_until(lambda: False, 0.2)
    assert player.returncode == 0, player.stderr()

    # Each tick, 1/40 s of wall time apart, advances the bag time by rate/40 s;
    # one step spans the change of rate.
    steps = np.diff(clock) * 1e-9
    np.testing.assert_allclose(steps[:3], fast / clock_rate_hz, atol=1e-8)
    np.testing.assert_allclose(steps[-3:], slow / clock_rate_hz, atol=1e-8)
    between = ~(np.isclose(steps, fast / clock_rate_hz, rtol=0.0, atol=1e-8)
                | np.isclose(steps, slow / clock_rate_hz, rtol=0.0, atol=1e-8))
    assert np.count_nonzero(between) <= 1
    assert np.all(steps <= fast / clock_rate_hz + 1e-8)
    # The ticks span the bag (the last one may come a little after the end).
    assert clock[0] == bag['a'][0]
    duration = (bag['a'][-1] - bag['a'][0]) * 1e-9
    assert duration - fast / clock_rate_hz <= (clock[-1] - clock[0]) * 1e-9 <= duration + 0.1


def test_player_loops_until_stopped(bag, env, probe, start_process):
    a = probe.listen('a')
    player = start_process('bag_player', env, parameters={
        'bag_path': str(bag['path']), 'rate': 4.0, 'loop': True, 'topics': ['/a'],
        **AFTER_DISCOVERY})
    assert probe.spin_until(lambda: len(a) > 2 * COUNT or player.returncode is not None)
    assert_clean_exit(player, 0, signal.SIGINT)
    np.testing.assert_array_equal(a[:2 * COUNT], np.tile(np.arange(COUNT), 2))


def test_player_filters_topics_and_applies_its_namespace(bag, env, context, start_process):
    probe = Probe(context, namespace='/p')
    try:
        a, b = probe.listen('a'), probe.listen('b')
        player = start_process('bag_player', env, namespace='/p', parameters={
            'bag_path': str(bag['path']), 'rate': 4.0, 'topics': ['a'],
            **AFTER_DISCOVERY})
        assert probe.spin_until(lambda: player.returncode is not None), player.stderr()
        probe.spin_until(lambda: len(a) == COUNT, 5.0)
    finally:
        probe.close()
    assert player.returncode == 0, player.stderr()
    np.testing.assert_array_equal(a, np.arange(COUNT))
    assert b == []


def test_player_refuses_a_drive_unless_remapped_or_allowed(tmp_path, env, probe, start_process):
    """A drive replayed onto a live graph would be its second publisher (docs/safety.md)."""
    path = tmp_path / 'drives'
    with Float64BagWriter(path, ['drive_voltage']) as writer:
        writer.write_many('drive_voltage', np.arange(COUNT) * 1_000_000, np.full(COUNT, 90.0))
    live = probe.listen('drive_voltage')
    refused = start_process('bag_player', env, parameters={'bag_path': str(path)})
    assert refused.wait(TIMEOUT) == 1, refused.stderr()
    errors = [line for line in refused.stderr().splitlines() if 'ERROR' in line]
    assert len(errors) == 1 and 'refusing to play /drive_voltage' in errors[0], errors
    played = probe.listen('played_drive_voltage')
    remapped = start_process('bag_player', env, parameters={
        'bag_path': str(path), **AFTER_DISCOVERY},
        remaps=(('drive_voltage', 'played_drive_voltage'),))
    assert probe.spin_until(lambda: remapped.returncode is not None), remapped.stderr()
    probe.spin_until(lambda: len(played) == COUNT, 5.0)
    assert remapped.returncode == 0 and played == [90.0] * COUNT, remapped.stderr()
    allowed = start_process('bag_player', env, parameters={
        'bag_path': str(path), 'play_drive_voltage': True, **AFTER_DISCOVERY})
    assert probe.spin_until(lambda: allowed.returncode is not None), allowed.stderr()
    probe.spin_until(lambda: len(live) == COUNT, 5.0)
    assert allowed.returncode == 0 and live == [90.0] * COUNT, allowed.stderr()


def test_unusable_bag_paths_are_one_line_errors(tmp_path, env, start_process):
    existing = tmp_path / 'existing'
    existing.mkdir()
    blocker = tmp_path / 'file'
    blocker.write_text('not a folder')
    corrupt = tmp_path / 'corrupt.mcap'
    corrupt.write_bytes(b'\x89MCAP0\r\n' + bytes(100))
    cases = [
        ('bag_recorder', {'output': str(existing)}, 'cannot create bag', 'exists already'),
        ('bag_recorder', {'output': str(blocker / 'bag')}, 'cannot create bag',
         'Not a directory'),
        ('bag_player', {'bag_path': str(corrupt)}, 'cannot read bag', 'corrupt.mcap'),
        ('bag_player', {'bag_path': str(tmp_path / 'missing')}, 'missing',
         'no such file or directory'),
    ]
    nodes = [start_process(node, env, parameters=parameters)
             for node, parameters, *_ in cases]
    for process, (_, _, what, why) in zip(nodes, cases):
        assert process.wait(TIMEOUT) == 1, process.stderr()
        errors = [line for line in process.stderr().splitlines() if 'ERROR' in line]
        assert len(errors) == 1 and what in errors[0] and why in errors[0], errors
        assert 'Traceback' not in process.stderr()
    assert not any(existing.iterdir())
