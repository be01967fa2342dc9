"""
Message records of rosbag2 MCAP storage, read a chunk at a time with numpy.

A run of equal-size message records of a chunk is a 2-D array of bytes (channel,
log time and payload are its columns), so no Python object is built per
message. It reaches into the rosbags 0.11 MCAP reader, as the writer does to flush.
"""

import numpy as np
from rosbags.rosbag2.storage_mcap import decompress, McapReader, read_exact

__all__ = ['chunk_messages', 'mcap_storages']

_MESSAGE = 0x05
_RECORD_HEADER = 9
# After the record header: channel (2), sequence (4), log time (8), publish time (8).
_CHANNEL = slice(9, 11)
_LOG_TIME = slice(15, 23)
_PAYLOAD = 31
_FIRST_PROBE = 64


def mcap_storages(reader):
    """
    Return the MCAP storages of an open AnyReader, one per file, if this module can read them.

    None if any storage is something else; rosbags then reads them.
    """
    if not reader.is2:
        return None
    storages = []
    for bag in reader.readers:
        storage = bag.storage
        if getattr(getattr(storage, 'metadata', None), 'compression_mode', None) == 'message':
            return None
        for inner in getattr(storage, 'storages', [storage]):
            if not isinstance(inner, McapReader) or not inner.chunks or inner.bio is None:
                return None
            storages.append(inner)
    return storages


def _run_length(buffer, start, size, count):
    """Return how many records from ``start`` on share the first one's header."""
    header = buffer[start:start + _RECORD_HEADER]
    checked = 1
    while checked < count:
        upto = min(count, max(_FIRST_PROBE, 2 * checked))
        rows = buffer[start + checked * size:start + upto * size].reshape(-1, size)
        bad = np.flatnonzero(np.any(rows[:, :_RECORD_HEADER] != header, axis=1))
        if bad.size:
            return checked + int(bad[0])
        checked = upto
    return count


def _message_runs(raw):
    """Yield ``(channels, log_times, payload_rows)`` of the runs of equal-size message records."""
    buffer = np.frombuffer(raw, dtype=np.uint8)
    end = buffer.size
    position = 0
    while position < end:
        if position + _RECORD_HEADER > end:
            raise ValueError(f'a record header at byte {position} runs past the chunk')
        length = int.from_bytes(raw[position + 1:position + _RECORD_HEADER], 'little')
        size = _RECORD_HEADER + length
        if position + size > end:
            raise ValueError(f'the record at byte {position} ({length} bytes) runs past the '
                             f'chunk ({end} bytes)')
        if raw[position] != _MESSAGE:
            position += size
            continue
        if size < _PAYLOAD:
            raise ValueError(f'invalid message record length {length}')
        count = _run_length(buffer, position, size, (end - position) // size)
        block = buffer[position:position + count * size].reshape(count, size)
        channels = np.ascontiguousarray(block[:, _CHANNEL]).view('<u2').ravel()
        stamps = np.ascontiguousarray(block[:, _LOG_TIME]).view('<u8').ravel()
        yield channels, stamps.astype(np.int64), block[:, _PAYLOAD:]
        position += count * size


def _chunk_bytes(storage, chunk):
    """Return a chunk's records, decompressed and checked."""
    bio = storage.bio
    bio.seek(chunk.chunk_start_offset + _RECORD_HEADER + 24)
    crc = int.from_bytes(read_exact(bio, 4), 'little')
    bio.seek(chunk.chunk_start_offset + _RECORD_HEADER + 40 + len(chunk.compression))
    data = read_exact(bio, chunk.compressed_size)
    return decompress(data, chunk.compression, chunk.uncompressed_size, crc)


def chunk_messages(storages, topics):
    """
    Yield ``(topic, stamps, payloads)`` of some topics, a run of a chunk at a time.

    Parameters
    ----------
    storages : list of McapReader
        From :func:`mcap_storages`.
    topics : collection of str
        Topic names as in the bag.

    Yields
    ------
    tuple
        Topic, log times (int64 [ns]) and payloads (uint8 rows, one per message).

    Raises
    ------
    ValueError
        If a chunk's records are malformed.
    rosbags.rosbag2.ReaderError
        If a chunk is truncated or fails its checksum.

    """
    for storage in storages:
        wanted = {connection.id: connection.topic for connection in storage.connections
                  if connection.topic in topics}
        for chunk in storage.chunks:
            if not any(chunk.channel_count.get(channel, 0) for channel in wanted):
                continue
            for channels, stamps, payloads in _message_runs(_chunk_bytes(storage, chunk)):
                for channel, topic in wanted.items():
                    mine = channels == channel
                    if np.all(mine):
                        yield topic, stamps, payloads
                    elif np.any(mine):
                        yield topic, stamps[mine], payloads[mine]
