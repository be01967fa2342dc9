"""Tests of the rosbag2 reader and writer of Float64 topics."""

from contextlib import closing
from pathlib import Path
import sqlite3
import subprocess
import sys
import textwrap
import tracemalloc

from hvi_ros.bags import (
    BagError, Float64BagWriter, read_float64_topics, resolve_topic, serialize_float64,
)
from hvi_ros.bags.mcap_chunks import mcap_storages
from hvi_ros.bags.reader import decode_float64
from hvi_ros.bags.writer import OFFERED_QOS
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime,
)
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Reader as Ros2Reader, StoragePlugin, Writer as Ros2Writer
from rosbags.typesys import get_typestore, Stores
import yaml

PACKAGE_ROOT = Path(__file__).resolve().parents[3]

TOPICS = ('drive_voltage', 'measured_displacement')

FLOAT64_RIHS01 = 'RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a'
"""Type description hash of std_msgs/msg/Float64 as published by ROS 2 Jazzy."""

JAZZY = get_typestore(Stores.ROS2_JAZZY)

SPECIAL_VALUES = np.array([0.0, -0.0, 1.5, -2.25e-7, 5e-324, 1.7976931348623157e308,
                           np.inf, -np.inf, np.nan])


def record(size=2000, seed=0):
    """Return stamps and two value arrays like a drive and its response."""
    rng = np.random.default_rng(seed)
    t_ns = 1_700_000_000_000_000_000 + np.arange(size, dtype=np.int64) * 100_000
    voltage = 45.0 - 45.0 * np.cos(np.arange(size) * 0.01)
    displacement = 3e-7 * voltage + 2e-8 * rng.standard_normal(size)
    return t_ns, voltage, displacement


def write_bag(path, storage='mcap', size=2000, nan_at=()):
    """Write the test record with the package's writer; return what was written."""
    t_ns, voltage, displacement = record(size)
    displacement[list(nan_at)] = np.nan
    with Float64BagWriter(path, TOPICS, storage=storage) as writer:
        writer.write_many(TOPICS[0], t_ns, voltage)
        writer.write_many('/' + TOPICS[1], t_ns + 50_000, displacement)
    return t_ns, voltage, displacement


def write_foreign_bag(path, topics, storage='mcap'):
    """Write a bag with rosbags alone: ``{topic: [(msgtype, stamp, message)]}``."""
    with Ros2Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()]) as writer:
        for topic, (msgtype, messages) in topics.items():
            connection = writer.add_connection(topic, msgtype, typestore=JAZZY)
            for stamp, message in messages:
                writer.write(connection, stamp, JAZZY.serialize_cdr(message, msgtype))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_is_exact(tmp_path, storage):
    """What the writer writes, the reader reads back bit for bit, NaN included."""
    t_ns, voltage, displacement = write_bag(tmp_path / 'bag', storage, nan_at=(7, 99))
    series = read_float64_topics(tmp_path / 'bag', TOPICS)
    t_v, v = series['drive_voltage']
    np.testing.assert_array_equal(t_v, t_ns)
    np.testing.assert_array_equal(v, voltage)
    assert t_v.dtype == np.int64 and v.dtype == np.float64
    t_y, y = series['measured_displacement']
    np.testing.assert_array_equal(t_y, t_ns + 50_000)
    np.testing.assert_array_equal(y, displacement)
    assert series['measured_displacement'].nonfinite_count == 2
    assert series['drive_voltage'].nonfinite_count == 0
    assert series['drive_voltage'].topic == '/drive_voltage'


def test_metadata_is_what_jazzy_reads(tmp_path):
    """Version 9, cdr, the Float64 hash and a reliable offered QoS per topic."""
    write_bag(tmp_path / 'bag', size=10)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 20
    topics = {entry['topic_metadata']['name']: entry for entry in
              info['topics_with_message_count']}
    assert set(topics) == {'/drive_voltage', '/measured_displacement'}
    for entry in topics.values():
        meta = entry['topic_metadata']
        assert entry['message_count'] == 10
        assert meta['type'] == 'std_msgs/msg/Float64'
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == FLOAT64_RIHS01
        (qos,) = meta['offered_qos_profiles']
        assert (qos['reliability'], qos['durability'], qos['history'], qos['depth']) == (
            'reliable', 'volatile', 'keep_last', 10)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_names_jazzy_as_its_distribution(tmp_path, storage):
    """metadata.yaml, the metadata inside the storage and sqlite3's schema say jazzy."""
    write_bag(tmp_path / 'bag', storage, size=10)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['ros_distro'] == 'jazzy'
    reader = Ros2Reader(tmp_path / 'bag')
    reader.open()
    try:
        assert reader.ros_distro == 'jazzy'
    finally:
        reader.close()
    if storage == 'sqlite3':
        with closing(sqlite3.connect(tmp_path / 'bag' / 'bag.db3')) as db:
            assert db.execute('SELECT ros_distro FROM schema').fetchall() == [('jazzy',)]
            ((embedded,),) = db.execute('SELECT metadata FROM metadata').fetchall()
        assert yaml.safe_load(embedded)['ros_distro'] == 'jazzy'
    else:
        # The serialized metadata of the rosbag2 metadata record (the header
        # still names rosbags as the library that wrote the file, as it is).
        data = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
        assert data.count(b'ros_distro: jazzy') == 1 and b'ros_distro: rosbags' not in data
    # The rest of the bag is unchanged: it reads back.
    np.testing.assert_array_equal(
        read_float64_topics(tmp_path / 'bag', [TOPICS[0]])[TOPICS[0]].values, record(10)[1])


INFINITE = {'sec': 9223372036, 'nsec': 854775807}
"""An infinite QoS duration as rosbag2 writes it (RMW_DURATION_INFINITE)."""


def jazzy_qos(reliability, durability, history='unknown', depth=0):
    """Return an offered QoS profile as rosbag2 of Jazzy writes it in metadata.yaml."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': INFINITE, 'lifespan': INFINITE,
            'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
            'avoid_ros_namespace_conventions': False}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_offered_qos_is_recorded_per_topic(tmp_path, storage):
    """The profiles set for a topic reach metadata.yaml and the storage's own topic records."""
    infinite = QosTime(**INFINITE)

    def profile(reliability, durability):
        return Qos(QosHistory.UNKNOWN, 0, reliability, durability, infinite, infinite,
                   QosLiveliness.AUTOMATIC, infinite, False)

    latched = profile(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)
    sensor = profile(QosReliability.BEST_EFFORT, QosDurability.VOLATILE)
    with Float64BagWriter(tmp_path / 'bag', ['a', 'b', 'c'], storage=storage) as writer:
        writer.set_offered_qos('a', [latched])
        writer.set_offered_qos('/b', [sensor, latched])
        writer.write_many('b', [1, 2], [1.0, 2.0])
        writer.write('a', 3, 3.0)
        with pytest.raises(BagError, match='has messages already'):
            writer.set_offered_qos('a', [sensor])
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topics = {entry['topic_metadata']['name']: entry for entry in
              info['rosbag2_bagfile_information']['topics_with_message_count']}
    qos = {name: entry['topic_metadata']['offered_qos_profiles']
           for name, entry in topics.items()}
    assert qos['/a'] == [jazzy_qos('reliable', 'transient_local')]
    assert qos['/b'] == [jazzy_qos('best_effort', 'volatile'),
                         jazzy_qos('reliable', 'transient_local')]
    # A topic left alone keeps the writer's own profile, and is in the bag without messages.
    assert qos['/c'] == [{**jazzy_qos('reliable', 'volatile', 'keep_last', 10),
                          'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
                          'liveliness_lease_duration': {'sec': 0, 'nsec': 0}}]
    assert topics['/c']['message_count'] == 0
    # The storage file alone (mcap channels, sqlite3 topics table) says the same.
    storage_file = tmp_path / 'bag' / f'bag.{"mcap" if storage == "mcap" else "db3"}'
    with AnyReader([storage_file], default_typestore=JAZZY) as reader:
        stored = {connection.topic: connection.ext.offered_qos_profiles
                  for connection in reader.connections}
    assert stored == {'/a': [latched], '/b': [sensor, latched], '/c': [OFFERED_QOS]}


def test_bulk_serialization_matches_rosbags():
    """The bulk bytes equal rosbags' serializer's, message by message."""
    float64 = JAZZY.types['std_msgs/msg/Float64']
    expected = b''.join(bytes(JAZZY.serialize_cdr(float64(data=float(value)),
                                                  'std_msgs/msg/Float64'))
                        for value in SPECIAL_VALUES)
    assert serialize_float64(SPECIAL_VALUES) == expected


def test_bulk_serialization_matches_rclpy():
    """And rclpy's own serialization, which is what ros2 bag record stores."""
    serialization = pytest.importorskip('rclpy.serialization')
    float64 = pytest.importorskip('std_msgs.msg').Float64
    expected = b''.join(serialization.serialize_message(float64(data=float(value)))
                        for value in SPECIAL_VALUES)
    assert serialize_float64(SPECIAL_VALUES) == expected


def test_bulk_decoding_handles_both_endians_and_falls_back():
    """Big-endian CDR decodes too; an unknown layout is left to the slow path."""
    float64 = JAZZY.types['std_msgs/msg/Float64']
    payloads = [bytes(JAZZY.serialize_cdr(float64(data=value), 'std_msgs/msg/Float64',
                                          little_endian=little))
                for value, little in ((1.5, True), (-3.0, False), (2.0 ** -20, False))]
    payloads += [b'\x00\x07\x00\x00' + bytes(8), bytes(16)]
    values, fallback = decode_float64(payloads)
    np.testing.assert_array_equal(values[:3], [1.5, -3.0, 2.0 ** -20])
    np.testing.assert_array_equal(fallback, [False, False, False, True, True])
    ros1, ros1_fallback = decode_float64([np.float64(0.25).tobytes(), b'\x00'], ros1=True)
    assert ros1[0] == 0.25 and list(ros1_fallback) == [False, True]


def _read_with_rosbags(path, topic):
    """Read a topic message by message with rosbags' own deserializer: the reference."""
    with AnyReader([path], default_typestore=JAZZY) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        pairs = [(stamp, reader.deserialize(data, c.msgtype).data)
                 for c, stamp, data in reader.messages(connections)]
    stamps, values = zip(*sorted(pairs, key=lambda pair: pair[0]))
    return np.array(stamps), np.array(values)


def test_mcap_chunks_with_interleaved_topics_and_other_types(tmp_path):
    """
    Chunks that mix topics, a String topic of varying sizes and big-endian payloads.

    The chunk reader cuts runs of equal-size records out of each chunk; what
    breaks a run (another size, a String) must be stepped over, and a
    payload not in plain little-endian CDR decoded the slow way.
    """
    float64 = JAZZY.types['std_msgs/msg/Float64']
    string = JAZZY.types['std_msgs/msg/String']
    rng = np.random.default_rng(3)
    with Ros2Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {topic: writer.add_connection(topic, kind, typestore=JAZZY)
                       for topic, kind in (('/a', 'std_msgs/msg/Float64'),
                                           ('/b', 'std_msgs/msg/Float64'),
                                           ('/text', 'std_msgs/msg/String'))}
        for k in range(30000):
            stamp = 1_000 + 7 * k
            choice = rng.integers(0, 10)
            if choice < 5:
                writer.write(connections['/a'], stamp, JAZZY.serialize_cdr(
                    float64(data=float(k)), 'std_msgs/msg/Float64'))
            elif choice < 9:
                data = JAZZY.serialize_cdr(float64(data=-0.5 * k), 'std_msgs/msg/Float64',
                                           little_endian=bool(k % 97))
                writer.write(connections['/b'], stamp, data)
            else:
                writer.write(connections['/text'], stamp, JAZZY.serialize_cdr(
                    string(data='x' * int(rng.integers(0, 40))), 'std_msgs/msg/String'))
    with AnyReader([tmp_path / 'bag'], default_typestore=JAZZY) as reader:
        assert mcap_storages(reader) is not None
    series = read_float64_topics(tmp_path / 'bag', ['a', 'b'])
    for topic in ('a', 'b'):
        stamps, values = _read_with_rosbags(tmp_path / 'bag', '/' + topic)
        np.testing.assert_array_equal(series[topic].t_ns, stamps)
        np.testing.assert_array_equal(series[topic].values, values)
    assert len(series['a']) + len(series['b']) > 25000


@pytest.mark.parametrize('storage, suffix', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_bare_storage_file(tmp_path, storage, suffix):
    """A storage file on its own, without its directory's metadata."""
    t_ns, voltage, _ = write_bag(tmp_path / 'bag', storage)
    series = read_float64_topics(tmp_path / 'bag' / f'bag{suffix}', ['drive_voltage'])
    np.testing.assert_array_equal(series['drive_voltage'].values, voltage)


def test_ros1_bag(tmp_path):
    """A ROS 1 bag: its serialization is the bare double."""
    noetic = get_typestore(Stores.ROS1_NOETIC)
    float64 = noetic.types['std_msgs/msg/Float64']
    t_ns, voltage, _ = record(50)
    with Ros1Writer(tmp_path / 'old.bag') as writer:
        connection = writer.add_connection('/drive_voltage', 'std_msgs/msg/Float64',
                                           typestore=noetic)
        for stamp, value in zip(t_ns.tolist(), voltage):
            writer.write(connection, stamp,
                         noetic.serialize_ros1(float64(data=value), 'std_msgs/msg/Float64'))
    t, v = read_float64_topics(tmp_path / 'old.bag', ['drive_voltage'])['drive_voltage']
    np.testing.assert_array_equal(t, t_ns)
    np.testing.assert_array_equal(v, voltage)


def test_topic_names_resolve():
    """Relative names match absolute ones, also under one namespace."""
    available = ['/drive_voltage', '/rig/measured_displacement', '/a/x', '/b/x']
    assert resolve_topic('drive_voltage', available) == '/drive_voltage'
    assert resolve_topic('/drive_voltage', available) == '/drive_voltage'
    assert resolve_topic('measured_displacement', available) == '/rig/measured_displacement'
    with pytest.raises(BagError, match='ambiguous.*/a/x, /b/x'):
        resolve_topic('x', available)
    with pytest.raises(BagError, match='not in the bag'):
        resolve_topic('/measured_displacement', available)


def test_progress_reaches_the_total(tmp_path):
    """The progress hook ends at the number of messages read."""
    write_bag(tmp_path / 'bag', size=300)
    calls = []
    read_float64_topics(tmp_path / 'bag', TOPICS, progress=lambda *a: calls.append(a))
    assert calls[-1] == (600, 600)


def test_writer_keeps_data_when_the_block_fails(tmp_path):
    """An error inside the with block still closes the bag with its data."""
    with pytest.raises(RuntimeError):
        with Float64BagWriter(tmp_path / 'bag', ['x']) as writer:
            writer.write('x', 5, 1.25)
            writer.write('/x', 6, 2.5)
            raise RuntimeError('stop')
    t, v = read_float64_topics(tmp_path / 'bag', ['x'])['x']
    assert t.tolist() == [5, 6] and v.tolist() == [1.25, 2.5]


def test_writer_refuses_bad_use(tmp_path):
    """Existing path, unknown topic, unknown storage, bad stamps."""
    write_bag(tmp_path / 'bag', size=5)
    with pytest.raises(BagError, match='exists'):
        Float64BagWriter(tmp_path / 'bag', ['x'])
    with pytest.raises(ValueError, match='storage'):
        Float64BagWriter(tmp_path / 'other', ['x'], storage='csv')
    with Float64BagWriter(tmp_path / 'new', ['x']) as writer:
        with pytest.raises(BagError, match='not declared'):
            writer.write('y', 0, 1.0)
        with pytest.raises(ValueError, match='integer'):
            writer.write_many('x', [0.5], [1.0])
        with pytest.raises(ValueError, match='>= 0'):
            writer.write_many('x', [-1], [1.0])
        with pytest.raises(ValueError, match='one time stamp per value'):
            writer.write_many('x', [1, 2], [1.0])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_flushing_keeps_the_bag_whole(tmp_path, storage):
    """Flushes between writes leave a complete, ordered bag after closing."""
    with Float64BagWriter(tmp_path / 'bag', ['x'], storage=storage) as writer:
        for block in range(3):
            stamps = np.arange(block * 100, (block + 1) * 100)
            writer.write_many('x', stamps, stamps * 0.5)
            writer.flush()
    t, v = read_float64_topics(tmp_path / 'bag', ['x'])['x']
    np.testing.assert_array_equal(t, np.arange(300))
    np.testing.assert_array_equal(v, np.arange(300) * 0.5)


_KILLED_WRITER = textwrap.dedent("""
    import os, sys
    from hvi_ros.bags import Float64BagWriter
    writer = Float64BagWriter(sys.argv[1], ['x'], storage=sys.argv[2])
    writer.write_many('x', list(range(1000)), [float(i) for i in range(1000)])
    writer.flush()
    writer.write_many('x', list(range(1000, 1500)), [0.0] * 500)
    os._exit(0)
""")


def _kill_writer(path, storage):
    env = {'PYTHONPATH': str(PACKAGE_ROOT), 'PATH': '/usr/bin:/bin'}
    subprocess.run([sys.executable, '-c', _KILLED_WRITER, str(path), storage], check=True,
                   env=env, timeout=120)


def test_killed_sqlite3_writer_keeps_flushed_messages(tmp_path):
    """sqlite3: committed messages survive; the bare .db3 is read."""
    _kill_writer(tmp_path / 'bag', 'sqlite3')
    assert not (tmp_path / 'bag' / 'metadata.yaml').exists()
    t, v = read_float64_topics(tmp_path / 'bag', ['x'])['x']
    assert t.size == 1000
    np.testing.assert_array_equal(v, np.arange(1000.0))


def test_killed_mcap_writer_is_reported_as_truncated(tmp_path):
    """mcap: without its footer the file is unreadable, and the error says so."""
    _kill_writer(tmp_path / 'bag', 'mcap')
    with pytest.raises(BagError, match='truncated.*mcap recover'):
        read_float64_topics(tmp_path / 'bag', ['x'])


def test_missing_path(tmp_path):
    """A path that does not exist."""
    with pytest.raises(BagError, match='no such file'):
        read_float64_topics(tmp_path / 'nothing', TOPICS)


@pytest.mark.parametrize('name', ['notes.txt', 'folder'])
def test_not_a_bag(tmp_path, name):
    """A file of another kind, or a directory without a bag in it."""
    target = tmp_path / name
    if name == 'folder':
        target.mkdir()
    else:
        target.write_text('hello')
    with pytest.raises(BagError, match='not a'):
        read_float64_topics(target, TOPICS)


def test_empty_bag(tmp_path):
    """A bag with topics but no messages."""
    Float64BagWriter(tmp_path / 'bag', TOPICS).close()
    with pytest.raises(BagError, match='empty'):
        read_float64_topics(tmp_path / 'bag', TOPICS)


def test_missing_topic_names_the_existing_ones(tmp_path):
    """The error lists the topics the bag has."""
    write_bag(tmp_path / 'bag', size=5)
    with pytest.raises(BagError, match="'voltage'.*/drive_voltage, /measured_displacement"):
        read_float64_topics(tmp_path / 'bag', ['voltage'])


def test_every_missing_topic_is_named(tmp_path):
    """Two mistyped topics: one error names both, with their roles."""
    write_bag(tmp_path / 'bag', size=5)
    with pytest.raises(BagError, match="^the voltage topic 'volts' and the displacement topic "
                       "'disp' are not in the bag; it has /drive_voltage, /measured_"):
        read_float64_topics(tmp_path / 'bag', ['volts', 'disp'],
                            roles=['voltage', 'displacement'])
    with pytest.raises(BagError, match="^topic 'volts' and topic 'disp' are not in the bag"):
        read_float64_topics(tmp_path / 'bag', ['volts', 'disp'])


def test_roles_must_name_different_topics(tmp_path):
    """The same topic given twice, under two spellings, is refused before reading."""
    write_bag(tmp_path / 'bag', size=5)
    with pytest.raises(BagError, match="voltage topic 'measured_displacement' and the "
                       "displacement topic '/measured_displacement' are the same topic"):
        read_float64_topics(tmp_path / 'bag', ['measured_displacement',
                                               '/measured_displacement'],
                            roles=['voltage', 'displacement'])
    # Without roles, one topic may be asked for under two names.
    series = read_float64_topics(tmp_path / 'bag', ['measured_displacement',
                                                    '/measured_displacement'])
    assert len(series['measured_displacement']) == 5


def _traced_peak_of_read(path):
    tracemalloc.start()
    try:
        read_float64_topics(path, TOPICS)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_grows_by_at_most_40_bytes_per_message(tmp_path):
    """
    The reader keeps arrays, not the messages' Python objects.

    The peak of the allocations grows with the message count by the slope
    between two bag sizes (the reader's fixed buffers, a storage chunk
    included, cancel out): at most 40 bytes per message.
    """
    peaks = {}
    for size in (40000, 80000):
        write_bag(tmp_path / f'bag{size}', size=size)
        peaks[size] = _traced_peak_of_read(tmp_path / f'bag{size}')
    per_message = (peaks[80000] - peaks[40000]) / (2 * 40000)
    assert 0.0 < per_message <= 40.0, per_message


def test_wrong_message_type(tmp_path):
    """A std_msgs/String topic is refused by name and type."""
    string = JAZZY.types['std_msgs/msg/String']
    write_foreign_bag(tmp_path / 'bag', {
        '/drive_voltage': ('std_msgs/msg/String', [(1, string(data='10 V'))])})
    with pytest.raises(BagError, match='/drive_voltage.*std_msgs/msg/String, expected'):
        read_float64_topics(tmp_path / 'bag', ['drive_voltage'])


def test_every_wrong_message_type_is_named_in_the_order_requested(tmp_path):
    """Two mistyped topics and a good one: one error names both, each with its type."""
    string, int32 = JAZZY.types['std_msgs/msg/String'], JAZZY.types['std_msgs/msg/Int32']
    write_foreign_bag(tmp_path / 'bag', {
        '/drive_voltage': ('std_msgs/msg/String', [(1, string(data='10 V'))]),
        '/good': ('std_msgs/msg/Float64', [(1, JAZZY.types['std_msgs/msg/Float64'](data=1.0))]),
        '/measured_displacement': ('std_msgs/msg/Int32', [(1, int32(data=3))])})
    expected = {
        ('drive_voltage', 'measured_displacement'):
            "topic '/drive_voltage' has type std_msgs/msg/String and topic "
            "'/measured_displacement' has type std_msgs/msg/Int32, expected "
            'std_msgs/msg/Float64',
        ('measured_displacement', 'good', 'drive_voltage'):
            "topic '/measured_displacement' has type std_msgs/msg/Int32 and topic "
            "'/drive_voltage' has type std_msgs/msg/String, expected std_msgs/msg/Float64",
    }
    for requested, message in expected.items():
        with pytest.raises(BagError) as raised:
            read_float64_topics(tmp_path / 'bag', list(requested))
        assert str(raised.value) == message


@pytest.mark.parametrize('storage, suffix, reason', [
    ('mcap', '.mcap', 'truncated'), ('sqlite3', '.db3', 'malformed')])
def test_truncated_storage(tmp_path, storage, suffix, reason):
    """A storage file cut in half is reported, not half read."""
    write_bag(tmp_path / 'bag', storage, size=20000)
    data_file = tmp_path / 'bag' / f'bag{suffix}'
    data = data_file.read_bytes()
    data_file.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match=f'cannot read bag.*{reason}'):
        read_float64_topics(tmp_path / 'bag', TOPICS)


def test_corrupt_mcap_bytes(tmp_path):
    """
    Overwritten records inside a chunk are reported as corruption.

    (Chunks written by rosbags carry no CRC, so bytes changed inside a
    payload alone would go unnoticed; these 4 kB reach record lengths.)
    """
    write_bag(tmp_path / 'bag', size=20000)
    data_file = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(data_file.read_bytes())
    data[2000:6096] = b'\xff' * 4096
    data_file.write_bytes(bytes(data))
    with pytest.raises(BagError, match='cannot read bag.*corrupt'):
        read_float64_topics(tmp_path / 'bag', TOPICS)
