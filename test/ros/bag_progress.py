"""What a recorder has written so far, read from its bag while it records.

The recorder writes a complete MCAP chunk every ``flush_period`` (cdsm_ros/recorder.py); the
file has no summary until it closes, so it is read front to back with the ``mcap`` stream
reader, up to the first record not yet written whole -- as cdsm_core.io.bag_recovery reads a
killed recorder's bag.  A test waits on this (the bag's own content) instead of a fixed
window whose yield depends on how the machine schedules the graph."""
from __future__ import annotations

from pathlib import Path

from mcap.records import Channel, Message, Schema

from cdsm_core.io.bag_format import typestore
from cdsm_core.io.bag_recovery import _complete_records


def flushed_messages(bag: Path, topics: set[str]) -> dict[str, list]:
    """topic -> the deserialized messages (rosbags' types) of ``topics`` in the chunks flushed
    so far, in file order; {} while the file does not exist yet."""
    files = sorted(Path(bag).glob('*.mcap'))
    if not files:
        return {}
    store = typestore()
    channels: dict[int, tuple[str, str]] = {}     # channel id -> (topic, schema name)
    schemas: dict[int, str] = {}
    out: dict[str, list] = {}
    with files[0].open('rb') as f:
        for record in _complete_records(f):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel) and record.topic in topics:
                channels[record.id] = (record.topic, schemas.get(record.schema_id, ''))
            elif isinstance(record, Message) and record.channel_id in channels:
                topic, msgtype = channels[record.channel_id]
                out.setdefault(topic, []).append(store.deserialize_cdr(record.data, msgtype))
    return out
