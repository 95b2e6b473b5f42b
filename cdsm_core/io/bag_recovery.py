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
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        try:
            with source.open('rb') as f:
                count = _copy(f, writer)
            writer.set_custom_data('cdsm.recovered_from', source.name)
        finally:
            writer.close()
    except Exception as err:     # a record read whole but unusable: name the file, leave it as it was
        shutil.rmtree(tmp_root, ignore_errors=True)
        raise BagError(f'{source}: cannot recover ({type(err).__name__}: {err})') from err
    source.rename(source.with_name(source.name + '.partial'))
    for item in target.iterdir():
        item.rename(path / item.name)
    shutil.rmtree(tmp_root)
    return count


def _copy(stream, writer: Writer) -> int:
    """Write every message of ``stream``'s complete records into ``writer`` with its channel's
    topic, type and offered QoS; returns the number of messages."""
    ts = typestore()
    schemas: dict[int, Schema] = {}
    conns: dict[int, object] = {}
    count = 0
    for record in _complete_records(stream):
        if isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel) and record.id not in conns:
            schema = schemas.get(record.schema_id)
            if schema is None:
                continue             # a channel without its schema cannot be typed
            meta = record.metadata.get('offered_qos_profiles')
            qos = parse_qos(meta) if meta else []
            store = ts if schema.name in ts.fielddefs else _store_with(schema)
            conns[record.id] = writer.add_connection(
                record.topic, schema.name, typestore=store, serialization_format=record.message_encoding,
                offered_qos_profiles=qos)
        elif isinstance(record, Message) and record.channel_id in conns:
            writer.write(conns[record.channel_id], record.log_time, record.data)
            count += 1
    return count


def _store_with(schema: Schema):
    """A Jazzy typestore that also knows a type only the bag defines (its schema, .msg or .idl
    text), so the rebuilt connection carries that definition and its true RIHS01 hash (a
    reader checks the two against each other)."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
    parse = get_types_from_idl if schema.encoding == 'ros2idl' else get_types_from_msg
    store = get_typestore(Stores.ROS2_JAZZY)     # a fresh store: the shared one stays plain Jazzy
    store.register(parse(schema.data.decode(), schema.name))
    return store
