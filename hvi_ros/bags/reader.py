"""
Read ``std_msgs/msg/Float64`` topics from ROS bags into numpy arrays.

rosbag2 (mcap, sqlite3, also without ``metadata.yaml``), bare storage files and ROS 1
bags; payloads are decoded in bulk with numpy, not one message at a time.
Time stamps are the bag's receive times [ns].
"""

from dataclasses import dataclass
from pathlib import Path

from hvi_ros.bags.mcap_chunks import chunk_messages, mcap_storages
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import ReaderError as Ros2ReaderError
from rosbags.typesys import get_typestore, Stores

__all__ = [
    'BagError', 'CDR_BE', 'CDR_LE', 'FLOAT64_TYPE', 'TopicSeries', 'bag_topics',
    'decode_float64', 'decode_rows', 'read_float64_topics', 'resolve_topic',
]

FLOAT64_TYPE = 'std_msgs/msg/Float64'
"""The one message type this reader accepts."""

CDR_LE = b'\x00\x01'
"""CDR encapsulation identifier of little-endian payloads."""

CDR_BE = b'\x00\x00'
"""CDR encapsulation identifier of big-endian payloads."""

_CDR_SIZE = 12
_ROS1_SIZE = 8
_STORAGE_SUFFIXES = ('.mcap', '.db3')
_PROGRESS_EVERY = 65536
_CHUNK = 4096
_ROSBAGS_ERRORS = (AnyReaderError, Ros1ReaderError, Ros2ReaderError)


class BagError(ValueError):
    """A bag cannot be read as asked; the message says why."""


@dataclass(frozen=True)
class TopicSeries:
    """
    The messages of one Float64 topic; iterates as ``(t_ns, values)``.

    Parameters
    ----------
    topic : str
        The topic's name in the bag.
    t_ns : numpy.ndarray
        Receive time stamps, int64 [ns].
    values : numpy.ndarray
        Message values, float64, NaN and inf kept.

    """

    topic: str
    t_ns: np.ndarray
    values: np.ndarray

    def __iter__(self):
        """Yield the time stamps, then the values."""
        yield self.t_ns
        yield self.values

    def __len__(self):
        """Return the number of messages."""
        return int(self.values.size)

    @property
    def nonfinite_count(self):
        """Return the number of NaN or infinite values."""
        return int(np.count_nonzero(~np.isfinite(self.values)))


def decode_float64(payloads, ros1=False):
    """
    Decode serialized Float64 payloads in bulk into ``(values, fallback)``.

    As :func:`decode_rows`; a payload of another length falls back too.
    """
    count = len(payloads)
    size = _ROS1_SIZE if ros1 else _CDR_SIZE
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=count)
    regular = lengths == size
    if np.all(regular):
        rows = np.frombuffer(b''.join(payloads), dtype=np.uint8).reshape(count, size)
        return decode_rows(rows, ros1)
    rows = np.frombuffer(b''.join(p for p, ok in zip(payloads, regular) if ok),
                         dtype=np.uint8).reshape(-1, size)
    values = np.full(count, np.nan)
    fallback = ~regular
    values[regular], fallback[regular] = decode_rows(rows, ros1)
    return values, fallback


def decode_rows(rows, ros1=False):
    """
    Decode serialized Float64 messages stored as rows of bytes.

    Parameters
    ----------
    rows : numpy.ndarray
        One message per row, uint8, shape ``(count, size)``.
    ros1 : bool, optional
        True for ROS 1 serialization (a bare little-endian double).

    Returns
    -------
    values : numpy.ndarray
        Decoded values, float64; NaN where ``fallback``.
    fallback : numpy.ndarray
        Mask of the rows in another layout, to deserialize the slow way.

    """
    count = rows.shape[0]
    if rows.shape[1] != (_ROS1_SIZE if ros1 else _CDR_SIZE):
        return np.full(count, np.nan), np.ones(count, dtype=bool)
    if ros1:
        return np.ascontiguousarray(rows).view('<f8').ravel().copy(), np.zeros(count, bool)
    kinds = rows[:, 0].astype(np.uint16) << 8 | rows[:, 1]
    data = np.ascontiguousarray(rows[:, 4:])
    values = np.full(count, np.nan)
    little = kinds == int.from_bytes(CDR_LE, 'big')
    big = kinds == int.from_bytes(CDR_BE, 'big')
    values[little] = data[little].view('<f8').ravel()
    values[big] = data[big].view('>f8').ravel()
    return values, ~(little | big)


def resolve_topic(requested, available):
    """
    Return the one bag topic of ``available`` that ``requested`` names, or raise BagError.

    An absolute name matches exactly; a relative one ``/name``, else the one topic
    ending in ``/name``.
    """
    available = sorted(available)
    if requested.startswith('/'):
        matches = [name for name in available if name == requested]
    else:
        exact = '/' + requested
        matches = [exact] if exact in available else [
            name for name in available if name.endswith(exact)]
    if len(matches) > 1:
        raise BagError(f'topic {requested!r} is ambiguous: it matches {", ".join(matches)}')
    if not matches:
        listed = ', '.join(available) if available else 'no topics'
        raise BagError(f'topic {requested!r} is not in the bag; it has {listed}')
    return matches[0]


def _storage_paths(path):
    """Return the paths to hand to AnyReader for a bag path, or raise."""
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir():
        if (path / 'metadata.yaml').exists():
            return [path]
        storages = sorted(p for p in path.iterdir() if p.suffix in _STORAGE_SUFFIXES)
        if len(storages) == 1:
            # A writer killed before it wrote metadata.yaml: read its storage.
            return storages
        if storages:
            raise BagError(f'{path}: no metadata.yaml and several storage files; '
                           f'regenerate it with "ros2 bag reindex"')
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml, no .mcap or '
                       f'.db3 file)')
    if path.suffix in _STORAGE_SUFFIXES + ('.bag',):
        return [path]
    raise BagError(f'{path}: not a bag (expected a rosbag2 directory, a .mcap, .db3 or '
                   f'.bag file)')


def _unreadable(path, error):
    """Return the BagError for an exception raised inside rosbags."""
    text = str(error) or type(error).__name__
    if 'end magic' in text:
        text = ('the MCAP file has no footer, so it is truncated (its writer was killed '
                'or the copy is incomplete); "mcap recover" rewrites its complete chunks')
    elif not isinstance(error, _ROSBAGS_ERRORS):
        # Not one of rosbags' own checks: the parser tripped over bad bytes.
        text = f'it looks corrupt ({type(error).__name__}: {text})'
    return BagError(f'cannot read bag {path}: {text}')


def _open(path):
    reader = AnyReader(_storage_paths(path), default_typestore=get_typestore(Stores.ROS2_JAZZY))
    try:
        reader.open()
    except Exception as error:  # Any parser failure means an unreadable bag.
        raise _unreadable(path, error) from None
    return reader


def bag_topics(path):
    """Return the topics of a bag, name to message type; BagError if it cannot be read."""
    path = Path(path)
    reader = _open(path)
    try:
        return {name: info.msgtype for name, info in reader.topics.items()}
    finally:
        reader.close()


def read_float64_topics(path, topics, progress=None, roles=None):
    """
    Read Float64 topics of a bag, holding 16 bytes per message.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory or storage file.
    topics : iterable of str
        Topic names, absolute or relative (see ``resolve_topic``).
    progress : callable, optional
        Called as ``progress(done, total)`` with message counts.
    roles : sequence of str, optional
        What each topic is (e.g. ``'voltage'``), for the messages; then they must differ.

    Returns
    -------
    dict
        Requested name to ``TopicSeries``, in receive-time order.

    Raises
    ------
    BagError
        If the bag is missing, unreadable or empty, or a topic is missing,
        ambiguous, empty, not Float64, or the same as one of another role.

    """
    path = Path(path)
    requested = list(topics)
    if roles is not None and len(roles) != len(requested):
        raise ValueError('give one role per topic')
    reader = _open(path)
    try:
        return _read(reader, path, requested, progress, roles)
    finally:
        reader.close()


def _described(wanted, role):
    return f'the {role} topic {wanted!r}' if role else f'topic {wanted!r}'


def _resolve_all(requested, roles, available):
    """Resolve every requested name; one error names all missing ones."""
    roles = roles or [None] * len(requested)
    names, missing = {}, []
    for wanted, role in zip(requested, roles):
        try:
            names[wanted] = resolve_topic(wanted, available)
        except BagError as error:
            if 'ambiguous' in str(error):
                raise
            missing.append(_described(wanted, role))
    if missing:
        listed = ', '.join(sorted(available)) if available else 'no topics'
        verb = 'is' if len(missing) == 1 else 'are'
        raise BagError(f'{" and ".join(missing)} {verb} not in the bag; it has {listed}')
    if roles[0] is not None:
        seen = {}
        for wanted, role in zip(requested, roles):
            other = seen.setdefault(names[wanted], (wanted, role))
            if other[1] != role:
                raise BagError(
                    f'the {other[1]} topic {other[0]!r} and the {role} topic {wanted!r} are '
                    f'the same topic, {names[wanted]}: give two different topics')
    return names


class _TopicChunks:
    """Stamps and values of one topic, decoded into arrays a chunk at a time."""

    def __init__(self, topic, reader, expected):
        self.topic = topic
        self._reader = reader
        self._stamps = []
        self._payloads = []
        self._t_ns = np.empty(max(int(expected), 1), dtype=np.int64)
        self._values = np.empty(self._t_ns.size)
        self.count = 0

    def add(self, stamp, payload):
        self._stamps.append(stamp)
        self._payloads.append(payload)
        if len(self._payloads) == _CHUNK:
            self._decode()

    def add_rows(self, stamps, rows):
        """Add messages given as arrays: stamps and serialized rows of bytes."""
        values, fallback = decode_rows(rows, ros1=not self._reader.is2)
        self._keep(stamps, values, fallback, lambda index: rows[index].tobytes())

    def _decode(self):
        if not self._payloads:
            return
        values, fallback = decode_float64(self._payloads, ros1=not self._reader.is2)
        self._keep(np.array(self._stamps, dtype=np.int64), values, fallback,
                   self._payloads.__getitem__)
        self._stamps, self._payloads = [], []

    def _keep(self, stamps, values, fallback, payload):
        for index in np.flatnonzero(fallback):
            try:
                values[index] = self._reader.deserialize(payload(index), FLOAT64_TYPE).data
            except Exception as error:  # The payload is corrupt.
                raise BagError(f'topic {self.topic!r}: message {self.count + index} cannot '
                               f'be decoded: {error}') from None
        end = self.count + values.size
        if end > self._values.size:
            size = max(end, 2 * self._values.size)
            self._t_ns = np.resize(self._t_ns, size)
            self._values = np.resize(self._values, size)
        self._t_ns[self.count:end] = stamps
        self._values[self.count:end] = values
        self.count = end

    def series(self):
        """Return the topic's ``TopicSeries``, in receive-time order."""
        self._decode()
        if not self.count:
            raise BagError(f'topic {self.topic!r} has no readable messages')
        t_ns, values = self._t_ns[:self.count], self._values[:self.count]
        self._t_ns = self._values = None
        if np.any(t_ns[1:] < t_ns[:-1]):
            order = np.argsort(t_ns, kind='stable')
            t_ns, values = t_ns[order], values[order]
        return TopicSeries(topic=self.topic, t_ns=t_ns, values=values)


def _read(reader, path, requested, progress, roles):
    infos = reader.topics
    if not reader.message_count:
        raise BagError(f'bag {path} is empty (no messages)')
    names = _resolve_all(requested, roles, infos)
    # Each topic once, in the order requested, so that errors name them stably.
    topics = list(dict.fromkeys(names.values()))
    mistyped = [f'topic {name!r} has type {infos[name].msgtype}' for name in topics
                if infos[name].msgtype != FLOAT64_TYPE]
    if mistyped:
        raise BagError(f'{" and ".join(mistyped)}, expected {FLOAT64_TYPE}')
    for name in topics:
        if not infos[name].msgcount:
            raise BagError(f'topic {name!r} has no messages')
    connections = [c for name in topics for c in infos[name].connections]
    total = sum(infos[name].msgcount for name in topics)
    chunks = {name: _TopicChunks(name, reader, infos[name].msgcount)
              for name in names.values()}
    storages = mcap_storages(reader)
    done = 0
    try:
        if storages is not None:
            reported = 0
            for topic, stamps, rows in chunk_messages(storages, set(chunks)):
                chunks[topic].add_rows(stamps, rows)
                done += stamps.size
                if progress is not None and done - reported >= _PROGRESS_EVERY:
                    reported = done
                    progress(done, total)
        else:
            for done, (connection, stamp, data) in enumerate(reader.messages(connections), 1):
                chunks[connection.topic].add(stamp, data)
                if progress is not None and done % _PROGRESS_EVERY == 0:
                    progress(done, total)
    except BagError:
        raise
    except Exception as error:  # Any parser failure means an unreadable bag.
        raise _unreadable(path, error) from None
    if progress is not None:
        progress(done, total)
    series = {}
    for name in list(chunks):
        series[name] = chunks.pop(name).series()
    return {wanted: series[name] for wanted, name in names.items()}
