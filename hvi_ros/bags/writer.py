"""
Write ``std_msgs/msg/Float64`` topics to a rosbag2 bag that ROS 2 Jazzy's ``ros2 bag`` reads.

Messages are serialized in bulk with numpy, byte for byte as rclpy does.
"""

from pathlib import Path
import re

from hvi_ros.bags.reader import BagError, CDR_LE, FLOAT64_TYPE
from hvi_ros.core.choices import require_choice
import numpy as np
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import get_typestore, Stores

__all__ = [
    'BAG_VERSION', 'Float64BagWriter', 'OFFERED_QOS', 'ROS_DISTRO', 'STORAGES', 'offered_qos',
    'serialize_float64',
]

BAG_VERSION = 9
"""rosbag2 metadata version written: the one ROS 2 Jazzy writes."""

ROS_DISTRO = 'jazzy'
"""Distribution the bags name in their metadata, as rosbag2 of Jazzy does."""

_NO_DURATION = QosTime(sec=0, nsec=0)

OFFERED_QOS = Qos(
    history=QosHistory.KEEP_LAST, depth=10, reliability=QosReliability.RELIABLE,
    durability=QosDurability.VOLATILE, deadline=_NO_DURATION, lifespan=_NO_DURATION,
    liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_NO_DURATION,
    avoid_ros_namespace_conventions=False)
"""QoS profile recorded as offered on a topic unless ``set_offered_qos`` gives its own."""

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
"""Storage formats by their rosbag2 names."""

_RECORD = 12
_NS_PER_S = 1_000_000_000
_PROGRESS_EVERY = 65536


def _duration(nanoseconds):
    sec, nsec = divmod(int(nanoseconds), _NS_PER_S)
    return QosTime(sec=sec, nsec=nsec)


def offered_qos(profile):
    """
    Return a publisher's QoS profile (rclpy's ``QoSProfile`` or alike) as a bag records it.

    Policies are rmw values, durations have ``nanoseconds``; infinite stays infinite.
    """
    return Qos(
        history=QosHistory(int(profile.history)), depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_duration(profile.deadline.nanoseconds),
        lifespan=_duration(profile.lifespan.nanoseconds),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_duration(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def serialize_float64(values):
    """Return the 12-byte little-endian CDR payloads of Float64 ``values``, concatenated."""
    values = np.asarray(values, dtype='<f8').ravel()
    records = np.zeros((values.size, _RECORD), dtype=np.uint8)
    records[:, :2] = np.frombuffer(CDR_LE, dtype=np.uint8)
    records[:, 4:] = values.view(np.uint8).reshape(-1, 8)
    return records.tobytes()


# rosbags 0.11 names itself as the distribution; its YAML has the key on a line of its own.
_ROSBAGS_DISTRO = re.compile(r'^(\s*ros_distro: )rosbags$', re.MULTILINE)


def _with_distro(text):
    return _ROSBAGS_DISTRO.sub(lambda match: match.group(1) + ROS_DISTRO, text)


class _JazzyWriter(Writer):
    """rosbags' writer, with Jazzy as the distribution wherever a bag names one."""

    def close(self):
        storage = self.storage
        if storage is not None:
            if isinstance(storage, Sqlite3Writer):
                storage.cursor.execute('UPDATE schema SET ros_distro = ?', (ROS_DISTRO,))
            close_storage = storage.close
            storage.close = lambda version, metadata: close_storage(
                version, _with_distro(metadata))
        super().close()
        if storage is not None:
            temporary = self.metapath.with_suffix('.yaml.tmp')
            temporary.write_text(_with_distro(self.metapath.read_text('utf8')), 'utf8')
            temporary.replace(self.metapath)


def _absolute(topic):
    return topic if topic.startswith('/') else '/' + topic


class Float64BagWriter:
    """
    Writer of Float64 topics to a new rosbag2 bag; also a context manager.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory to create; must not exist.
    topics : iterable of str
        Topic names; relative names are made absolute.
    storage : {'mcap', 'sqlite3'}, optional
        Storage format.

    Raises
    ------
    ValueError
        If the storage format is unknown or no topic is given.
    BagError
        If the path exists already.

    """

    def __init__(self, path, topics, storage='mcap'):
        require_choice('storage', storage, STORAGES)
        self.path = Path(path)
        self.topics = list(dict.fromkeys(_absolute(topic) for topic in topics))
        if not self.topics:
            raise ValueError('give at least one topic')
        self.storage_format = storage
        try:
            writer = _JazzyWriter(self.path, version=BAG_VERSION,
                                  storage_plugin=STORAGES[self.storage_format])
            writer.open()
        except WriterError as error:
            raise BagError(str(error)) from None
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._offered_qos = {topic: [OFFERED_QOS] for topic in self.topics}
        # A topic's connection is added with its first message (or at close),
        # so that its offered QoS can be set until then.
        self._connections = {}
        self._writer = writer

    def __enter__(self):
        """Return the open writer."""
        return self

    def __exit__(self, exc_type, exc, traceback):
        """Close the bag, keeping what was written even if the block failed."""
        if exc_type is None:
            self.close()
            return
        try:
            self.close()
        except Exception:  # The block's own error is the one to report.
            pass

    def _declared(self, topic):
        if self._writer is None:
            raise BagError(f'bag {self.path} is closed')
        name = _absolute(topic)
        if name not in self._offered_qos:
            raise BagError(f'topic {topic!r} was not declared; the bag has '
                           f'{", ".join(self.topics)}')
        return name

    def _connection(self, topic):
        name = self._declared(topic)
        if name not in self._connections:
            self._connections[name] = self._writer.add_connection(
                name, FLOAT64_TYPE, typestore=self._typestore,
                offered_qos_profiles=self._offered_qos[name])
        return self._connections[name]

    def set_offered_qos(self, topic, profiles):
        """
        Set the QoS profiles (rosbags ``Qos``, one per publisher) offered on a topic.

        Raises BagError once the topic has messages, or if it is not declared.
        """
        name = self._declared(topic)
        if name in self._connections:
            raise BagError(f'topic {name} has messages already: its offered QoS is written')
        self._offered_qos[name] = list(profiles)

    def write(self, topic, t_ns, value):
        """Write one message: ``topic``, receive time ``t_ns`` [ns] and ``value``."""
        self.write_many(topic, [t_ns], [value])

    def write_many(self, topic, t_ns, values, progress=None):
        """
        Write many messages of one topic.

        Parameters
        ----------
        topic : str
            A declared topic.
        t_ns : array_like
            Receive time stamps, integers >= 0 [ns].
        values : array_like
            Message values, one per stamp.
        progress : callable, optional
            Called as ``progress(done, total)``.

        Raises
        ------
        ValueError
            If the lengths disagree or a stamp is negative or not an integer.

        """
        connection = self._connection(topic)
        stamps = np.asarray(t_ns)
        values = np.asarray(values, dtype=float).ravel()
        if stamps.ndim != 1 or stamps.size != values.size:
            raise ValueError('need one time stamp per value')
        if stamps.size and not np.issubdtype(stamps.dtype, np.integer):
            raise ValueError(f'time stamps must be integer nanoseconds, got {stamps.dtype}')
        if np.any(stamps < 0):
            raise ValueError('time stamps must be >= 0 ns')
        payload = serialize_float64(values)
        write = self._writer.write
        for index, stamp in enumerate(stamps.tolist()):
            write(connection, stamp, payload[_RECORD * index:_RECORD * (index + 1)])
            if progress is not None and (index + 1) % _PROGRESS_EVERY == 0:
                progress(index + 1, stamps.size)
        if progress is not None:
            progress(stamps.size, stamps.size)

    def flush(self):
        """
        Make everything written so far survive a killed process.

        Reaches into the rosbags 0.11 storage writers, which only commit on close.
        """
        storage = self._writer.storage if self._writer is not None else None
        if storage is None:
            return
        if self.storage_format == 'sqlite3':
            storage.conn.commit()
        else:
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()

    def close(self):
        """Write the remaining messages and the metadata; closing twice is harmless."""
        if self._writer is None:
            return
        for topic in self.topics:
            self._connection(topic)
        writer, self._writer = self._writer, None
        writer.close()
