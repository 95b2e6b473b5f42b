"""Recovering a bag whose writer was killed (SIGKILL, power loss, a crash).

Such a bag has no metadata.yaml and an MCAP file without its summary, its last chunk
possibly cut short.  :func:`recover_bag` reads the file front to back with the ``mcap``
package's non-seeking reader (:class:`mcap.stream_reader.StreamReader`: it needs no summary
and no index) and copies every record it reads whole into a fresh bag, stopping at the first
record cut short (the torn chunk) -- what ``ros2 bag reindex`` does for rosbag2's own writer.
The recorder and :meth:`cdsm_core.io.bag_writer.BagWriter.flush` write a complete chunk
every flush period, so at most that much of a run is lost.  ``cdsm recover BAG`` runs it.
"""
from __future__ import annotations

import shutil
import struct
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, DataEnd, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from zstandard import ZstdError

from cdsm_core.io.bag_format import BagError, typestore

__all__ = ['recover_bag']

_MAGIC = b'\x89MCAP0\r\n'


def _complete_records(stream):
    """The MCAP records of ``stream`` in file order (a chunk's schemas, channels and messages
    once the whole chunk is read), up to the end of the data section or the first record that
    cannot be read whole: the point where the writer was killed."""
    records = StreamReader(stream).records
    while True:
        try:
            record = next(records)
        except StopIteration:        # the footer: a complete file
            return
        except (McapError, struct.error, ValueError, ZstdError):
            # EndOfFile: a record cut short; struct.error: its length or a field cut short;
            # ValueError: a string cut mid-character; ZstdError: a damaged compressed chunk
            return
        if isinstance(record, DataEnd):
            return                   # the summary section repeats schemas and channels: not needed
        yield record


def recover_bag(path: str | Path) -> int:
    """Rebuild a bag left unclosed by a killed writer from every complete MCAP record.

    The truncated file is kept as ``<name>.mcap.partial``; the directory gets a complete
    MCAP file and metadata.yaml (offered QoS from the channels, ``custom_data``
    ``cdsm.recovered_from`` naming the partial file).  Returns the number of messages
    recovered; messages after the last complete chunk are lost."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: no such bag directory')
    if (path / 'metadata.yaml').exists():
        raise BagError(f'{path} has a metadata.yaml: it was closed cleanly, nothing to recover')
    files = sorted(path.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{path}: expected exactly one .mcap file to recover, found {len(files)}')
    source = files[0]
    with source.open('rb') as f:
        magic = f.read(len(_MAGIC))
    if len(magic) < len(_MAGIC):
        raise BagError(f'{source} holds no data: the writer died before its first flush')
    if magic != _MAGIC:
        raise BagError(f'{source} is not an MCAP file (bad magic)')

    tmp_root = path.parent / f'.{path.name}.recovering'
    if tmp_root.exists():
        shutil.rmtree(tmp_root)
    tmp_root.mkdir()
    target = tmp_root / path.name
    ts = typestore()
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    schemas: dict[int, Schema] = {}
    conns: dict[int, object] = {}
    count = 0
    try:
        with source.open('rb') as f:
            for record in _complete_records(f):
                if isinstance(record, Schema):
                    schemas.setdefault(record.id, record)
                elif isinstance(record, Channel) and record.id not in conns:
                    schema = schemas.get(record.schema_id)
                    if schema is None:
                        continue             # a channel without its schema cannot be typed
                    meta = record.metadata.get('offered_qos_profiles')
                    qos = parse_qos(meta) if meta else []
                    if schema.name in ts.fielddefs:
                        conn = writer.add_connection(record.topic, schema.name, typestore=ts,
                                                     serialization_format=record.message_encoding,
                                                     offered_qos_profiles=qos)
                    else:                    # a type defined only in the bag: its own definition
                        conn = writer.add_connection(record.topic, schema.name, msgdef=schema.data.decode(),
                                                     rihs01='RIHS01_' + '0' * 64,
                                                     serialization_format=record.message_encoding,
                                                     offered_qos_profiles=qos)
                    conns[record.id] = conn
                elif isinstance(record, Message) and record.channel_id in conns:
                    writer.write(conns[record.channel_id], record.log_time, record.data)
                    count += 1
        writer.set_custom_data('cdsm.recovered_from', source.name)
    finally:
        writer.close()
    source.rename(source.with_name(source.name + '.partial'))
    for item in target.iterdir():
        item.rename(path / item.name)
    shutil.rmtree(tmp_root)
    return count
