"""cdsm_core.io bags (bag_writer, bag_reader, cdr, bag_recovery): round trips, byte-exact CDR templates,
recovery after a kill or a cut anywhere in a chunk, speed, clear errors."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability

from cdsm_core.io.bag_format import BagError, qos_profile, typestore
from cdsm_core.io.bag_reader import bag_info, read_bag, unflatten_named_values
from cdsm_core.io.bag_recovery import recover_bag
from cdsm_core.io.bag_writer import BagWriter
from cdsm_core.io.cdr import joint_state_template, trajectory_template
from cdsm_core.io.topics import DIAGNOSTIC_ARRAY, JOINT_STATE, POSE_STAMPED
from cdsm_core.runtime.named_values import flatten_state

ROOT = Path(__file__).resolve().parents[2]
JOINTS = ['joint_1', 'joint_2', 'joint_3']
CABLES = [f'cable_{i + 1}' for i in range(6)]


def _reference_serialize_joint_state(ns, names, p, v, e, frame_id=''):
    ts = typestore()
    T = ts.types
    msg = T[JOINT_STATE](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id),
        name=list(names), position=np.asarray(p, float), velocity=np.asarray(v, float),
        effort=np.asarray(e, float))
    return bytes(ts.serialize_cdr(msg, JOINT_STATE))


def test_round_trip_exact(tmp_path):
    rng = np.random.default_rng(1)
    n = 300
    t = 12.0 + np.arange(n) * 0.004
    q, dq = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    tau = rng.uniform(20, 800, size=(n, 6))
    qd = rng.normal(size=(n, 3, 3))
    pos, quat = rng.normal(size=(n, 3)), rng.normal(size=(n, 4))
    pi_hat = rng.normal(size=(n, 13))
    qos = {'/cable_tensions': qos_profile('best_effort', 5)}
    path = tmp_path / 'run'
    with BagWriter(path, qos=qos, custom_data={'cdsm.law': 'theorem1'}) as bag:
        for k in range(n):
            bag.joint_state('/joint_states', t[k], JOINTS, q[k], dq[k])
            bag.joint_state('/cable_tensions', t[k], CABLES, effort=tau[k], log_time=int(t[k] * 1e9) + 777)
            bag.joint_trajectory('/joint_reference', t[k], JOINTS, qd[k, 0], qd[k, 1], qd[k, 2])
            bag.pose('/end_effector', t[k], pos[k], quat[k], frame_id='base')
            bag.named_values('/high_level_controller/state', t[k],
                             {'sigma_q': q[k], 'pi_hat': pi_hat[k], 'zeta_hat': dq[k, 0], 'status': k % 2})
            if k % 100 == 0:
                bag.diagnostics(t[k], [{'name': 'hardware_node: loop', 'level': 1, 'message': 'late',
                                        'values': {'period_ms': 4.25, 'overruns': 3}}])
    data = read_bag(path)
    ns = np.rint(t * 1e9).astype(np.int64)
    js = data['/joint_states']
    assert js.names == JOINTS and np.array_equal(js.position, q) and np.array_equal(js.velocity, dq)
    assert js.effort is None
    assert np.array_equal(js.stamp_ns, ns) and np.array_equal(js.log_time, ns)
    ct = data['/cable_tensions']
    assert np.array_equal(ct.effort, tau) and np.array_equal(ct.log_time, ns + 777)
    assert ct.qos[0].reliability == QosReliability.BEST_EFFORT and ct.qos[0].depth == 5
    assert js.qos[0].reliability == QosReliability.RELIABLE and js.qos[0].depth == 10
    ref = data['/joint_reference']
    for attr, i in (('position', 0), ('velocity', 1), ('acceleration', 2)):
        assert np.array_equal(getattr(ref, attr), qd[:, i])
    ee = data['/end_effector']
    assert np.array_equal(ee.position, pos) and np.array_equal(ee.orientation, quat)
    named = data['/high_level_controller/state'].named()
    assert np.array_equal(named['pi_hat'], pi_hat) and np.array_equal(named['status'], np.arange(n) % 2)
    assert data['/high_level_controller/state'].names[:4] == ['sigma_q.1', 'sigma_q.2', 'sigma_q.3', 'pi_hat.1']
    diag = data['/diagnostics']
    assert len(diag) == 3 and diag.msgtype == DIAGNOSTIC_ARRAY
    status = diag.messages[0].status[0]
    assert (status.name, status.level, status.message) == ('hardware_node: loop', 1, 'late')
    assert {kv.key: kv.value for kv in status.values} == {'period_ms': '4.25', 'overruns': '3'}
    info = bag_info(path)
    assert info['custom_data'] == {'cdsm.law': 'theorem1'}
    assert info['topics']['/end_effector']['msgtype'] == POSE_STAMPED
    # an independent reader sees the same: AnyReader + rosbags' own deserializer
    with AnyReader([path]) as reader:
        conn = next(c for c in reader.connections if c.topic == '/joint_states')
        msgs = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages([conn])]
    assert np.array_equal(np.array([m.position for m in msgs]), q)


def test_compressed_bag_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    q = np.round(rng.normal(size=(2000, 3)), 3)       # sensor-like resolution compresses
    t = np.arange(2000) * 0.004
    with BagWriter(tmp_path / 'plain') as bag:
        bag.joint_states('/joint_states', t, JOINTS, q)
    with BagWriter(tmp_path / 'zstd', compress=True) as bag:
        bag.joint_states('/joint_states', t, JOINTS, q)
    assert np.array_equal(read_bag(tmp_path / 'zstd')['/joint_states'].position, q)
    size = {name: (tmp_path / name / f'{name}.mcap').stat().st_size for name in ('plain', 'zstd')}
    assert size['zstd'] < 0.7 * size['plain']


def test_batch_and_single_writes_are_byte_identical(tmp_path):
    rng = np.random.default_rng(2)
    n = 50
    t = np.arange(n) * 0.004
    q, tau = rng.normal(size=(n, 3)), rng.normal(size=(n, 6))
    pos, quat = rng.normal(size=(n, 3)), rng.normal(size=(n, 4))
    with BagWriter(tmp_path / 'a') as bag:
        for k in range(n):
            bag.joint_state('/joint_states', t[k], JOINTS, q[k], q[k], q[k])
            bag.joint_trajectory('/tension_setpoint', t[k], CABLES, tau[k], tau[k])
            bag.pose('/end_effector', t[k], pos[k], quat[k])
            bag.named_values('/low_level_controller/state', t[k], {'e': tau[k], 'zeta': q[k, 0]})
    with BagWriter(tmp_path / 'b') as bag:
        bag.joint_states('/joint_states', t, JOINTS, q, q, q)
        bag.joint_trajectories('/tension_setpoint', t, CABLES, tau, tau)
        bag.poses('/end_effector', t, pos, quat)
        bag.named_values_batch('/low_level_controller/state', t, {'e': tau, 'zeta': q[:, 0]})

    def raw(path):
        with AnyReader([path]) as reader:
            return sorted((c.topic, ts, bytes(d)) for c, ts, d in reader.messages())
    assert raw(tmp_path / 'a') == raw(tmp_path / 'b')


names_st = st.lists(st.text(alphabet='abcxyz_0123456789', min_size=0, max_size=12), max_size=7)
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=60, deadline=None)
@given(names=names_st, data=st.data(), ns=st.integers(0, 2**31 * 10**9 - 1), frame=st.text(max_size=5))
def test_template_matches_rosbags_serializer(names, data, ns, frame):
    k = len(names)
    arrays = [np.array(data.draw(st.lists(floats, min_size=k, max_size=k) | st.just([]))) for _ in range(3)]
    tpl = joint_state_template(tuple(names), tuple(a.size for a in arrays), frame)
    assert tpl.one(ns, [a.astype('<f8') for a in arrays]) == _reference_serialize_joint_state(ns, names, *arrays,
                                                                                              frame_id=frame)
    # and the vectorized decoder inverts it
    rows = np.frombuffer(tpl.one(ns, [a.astype('<f8') for a in arrays]), np.uint8)[None, :]
    stamps, back = tpl.decode(rows)
    assert stamps[0] == ns
    for a, b in zip(arrays, back):
        assert a.astype('<f8').tobytes() == b[0].tobytes()


def test_trajectory_template_matches_rosbags_serializer():
    ts = typestore()
    T = ts.types
    p, v, a = np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])
    msg = T['trajectory_msgs/msg/JointTrajectory'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=7, nanosec=9), frame_id=''),
        joint_names=['a', 'bb'],
        points=[T['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=p, velocities=v, accelerations=a, effort=np.zeros(0),
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=0, nanosec=0))])
    tpl = trajectory_template(('a', 'bb'), (2, 2, 2, 0), '', 0)
    assert tpl.one(7_000_000_009, [p, v, a, np.zeros(0)]) == bytes(ts.serialize_cdr(msg, msg.__msgtype__))


def test_changing_names_fall_back_and_fill_nan(tmp_path):
    with BagWriter(tmp_path / 'b') as bag:
        bag.joint_state('/x', 0.0, ['a', 'b'], [1.0, 2.0])
        bag.joint_state('/x', 0.1, ['b', 'c'], [3.0, 4.0], [5.0, 6.0])
        bag.joint_state('/x', 0.2, ['a', 'b'], [7.0, 8.0])
    x = read_bag(tmp_path / 'b')['/x']
    assert x.names == ['a', 'b', 'c']
    np.testing.assert_array_equal(x.position, [[1, 2, np.nan], [np.nan, 3, 4], [7, 8, np.nan]])
    np.testing.assert_array_equal(x.velocity, [[np.nan] * 3, [np.nan, 5, 6], [np.nan] * 3])


@pytest.mark.parametrize('first', ['empty', 'one'])
def test_receipts_with_varying_lengths_and_empty_messages(tmp_path, first):
    """Command receipts: 0..k entries per message; the one-layout fast path must give way to
    the general reader, entries landing in their named columns, absent ones NaN."""
    rows = [[], [(1e-3, 4e-3)], [(2e-3, 4e-3), (5e-3, 8e-3)], [], [(3e-3, 4e-3)]]
    if first == 'one':
        rows = rows[1:] + rows[:1]
    with BagWriter(tmp_path / 'b') as bag:
        for i, entries in enumerate(rows):
            bag.joint_state('/r', 0.004 * i, [f'command_{j + 1}' for j in range(len(entries))],
                            [e[0] for e in entries], [e[1] for e in entries])
        for i in range(3):                       # a topic whose every message is empty
            bag.joint_state('/empty', 0.004 * i, [], [], [])
    data = read_bag(tmp_path / 'b')
    r = data['/r']
    assert r.names == ['command_1', 'command_2'] and len(r) == len(rows)
    np.testing.assert_array_equal(r.stamp_ns, [4_000_000 * i for i in range(len(rows))])
    want_p = np.full((len(rows), 2), np.nan)
    want_v = np.full((len(rows), 2), np.nan)
    for i, entries in enumerate(rows):
        for j, (lat, age) in enumerate(entries):
            want_p[i, j], want_v[i, j] = lat, age
    np.testing.assert_array_equal(r.position, want_p)
    np.testing.assert_array_equal(r.velocity, want_v)
    assert r.effort is None
    empty = data['/empty']
    assert len(empty) == 3 and empty.names == [] and empty.position is None and empty.velocity is None


def test_named_values_round_trip_and_agree_with_the_nodes_convention(tmp_path):
    """The writer names a state as the nodes do (flatten_state) and the reader groups it back."""
    state = {'sigma_q': np.array([1.0, 2.0, 3.0]), 'zeta_hat': 4.5, 'status': 1, 'pi_hat': np.arange(13.0)}
    names, values = flatten_state(state)
    assert names[:5] == ['sigma_q.1', 'sigma_q.2', 'sigma_q.3', 'zeta_hat', 'status']
    back = unflatten_named_values(names, values)
    assert np.array_equal(back['pi_hat'], np.arange(13.0)) and back['zeta_hat'] == 4.5
    with BagWriter(tmp_path / 'b') as bag:
        bag.named_values('/s', 0.0, state)
    data = read_bag(tmp_path / 'b')['/s']
    assert data.names == names
    named = data.named()
    assert np.array_equal(named['sigma_q'], [[1.0, 2.0, 3.0]]) and np.array_equal(named['status'], [1.0])


def test_clear_errors(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        read_bag(tmp_path / 'missing')
    (tmp_path / 'plain').mkdir()
    with pytest.raises(BagError, match='is not a rosbag2 bag'):
        read_bag(tmp_path / 'plain')
    (tmp_path / 'file.txt').write_text('x')
    with pytest.raises(BagError, match='is not a rosbag2 bag'):
        read_bag(tmp_path / 'file.txt')
    (tmp_path / 'garbage').mkdir()
    (tmp_path / 'garbage' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    with pytest.raises(BagError, match='cannot open bag'):
        read_bag(tmp_path / 'garbage')
    with BagWriter(tmp_path / 'ok') as bag:
        with pytest.raises(ValueError, match='position has 2 entries'):
            bag.joint_state('/j', 0.0, JOINTS, [1.0, 2.0])
        with pytest.raises(ValueError, match=r'shape \(3, 3\)'):
            bag.joint_states('/j', [0, 1, 2], JOINTS, np.zeros((3, 2)))
        bag.joint_state('/j', 0.0, JOINTS, [1.0, 2.0, 3.0])
        with pytest.raises(BagError, match='cannot also write'):
            bag.pose('/j', 0.0, [0, 0, 0])
        with pytest.raises(ValueError, match='outside builtin_interfaces/Time'):
            bag.joint_state('/j', 3e9, JOINTS)
    with pytest.raises(BagError, match='exists already'):
        BagWriter(tmp_path / 'ok')


def _write_flushed(path: Path, chunks: int, per_chunk: int, compress: bool = False) -> list[int]:
    """Write ``chunks`` flushed chunks; returns the file size after each flush."""
    sizes = []
    mcap = path / f'{path.name}.mcap'
    bag = BagWriter(path, compress=compress).open()
    k = 0
    for _ in range(chunks):
        for _ in range(per_chunk):
            bag.joint_state('/joint_states', k * 0.004, JOINTS, [k, 0.0, 0.0])
            bag.pose('/end_effector', k * 0.004, [k, 0.0, 0.0])
            k += 1
        bag.flush()
        sizes.append(mcap.stat().st_size)
    return sizes   # never closed: like a killed writer


@pytest.mark.parametrize('compress', [False, True])
def test_recover_after_kill_keeps_every_complete_chunk(tmp_path, compress):
    src = tmp_path / 'src'
    sizes = _write_flushed(src, chunks=4, per_chunk=100, compress=compress)
    full = (src / 'src.mcap').read_bytes()
    assert len(full) == sizes[-1]
    # a chunk record starts right where the previous flush ended.  Cut the file: 20 bytes into
    # chunk 3's record; right after chunk 3 and its index; 20 bytes into chunk 4's record; one
    # byte short of the end (chunk 4 complete, only its message index cut); in the header
    for cut, expected_chunks in ((sizes[1] + 20, 2), (sizes[2], 3), (sizes[2] + 20, 3),
                                 (sizes[3] - 1, 4), (40, 0)):
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / f'cut{cut}.mcap').write_bytes(full[:cut])
        with pytest.raises(BagError, match='was not closed'):
            read_bag(bag)
        count = recover_bag(bag)
        assert count == expected_chunks * 200
        data = read_bag(bag)
        if expected_chunks:
            js = data['/joint_states']
            assert np.array_equal(js.position[:, 0], np.arange(expected_chunks * 100))
            assert js.qos[0].reliability == QosReliability.RELIABLE
        with AnyReader([bag]) as reader:         # a complete bag for every reader
            assert reader.message_count == count
        assert (bag / f'cut{cut}.mcap.partial').exists()
        with pytest.raises(BagError, match='nothing to recover'):
            recover_bag(bag)


def _top_level_chunks(data: bytes) -> list[tuple[int, int]]:
    """(start, end) byte offsets of every top-level chunk record, found by walking the MCAP
    framing as the specification defines it (magic, then records: opcode u8, length u64 LE,
    body), independently of the mcap package the recovery reads with."""
    pos, chunks = 8, []
    while pos + 9 <= len(data):
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], 'little')
        if opcode == 0x06:
            chunks.append((pos, pos + 9 + length))
        pos += 9 + length
    return chunks


@pytest.mark.parametrize('compress', [False, True])
def test_recover_a_file_cut_anywhere_in_a_chunk_loses_only_that_chunk(tmp_path, compress):
    """Cut inside chunk k -- in its opcode/length, right after them, in its fixed fields, in its
    compression string's length, in its data, one byte short -- and exactly chunks 0..k-1
    come back; cut after its record or inside its message index and chunk k comes back too."""
    per_chunk = 100
    src = tmp_path / 'src'
    _write_flushed(src, chunks=4, per_chunk=per_chunk, compress=compress)
    full = (src / 'src.mcap').read_bytes()
    chunks = _top_level_chunks(full)
    assert len(chunks) == 4
    cases = []
    for k, (start, end) in enumerate(chunks):
        size = end - start
        for offset in (1, 9, 9 + 20, 9 + 30, 9 + size // 2, size - 1):
            cases.append((start + offset, k))
        cases += [(end, k + 1), (end + 5, k + 1)]     # the chunk whole, its message index not (or cut)
    for i, (cut, whole) in enumerate(cases):
        bag = tmp_path / f'cut{i}'
        bag.mkdir()
        (bag / f'cut{i}.mcap').write_bytes(full[:cut])
        count = recover_bag(bag)
        assert count == 2 * per_chunk * whole, (cut, whole)
        data = read_bag(bag)
        if whole:
            assert np.array_equal(data['/joint_states'].position[:, 0], np.arange(per_chunk * whole))
            assert np.array_equal(data['/end_effector'].position[:, 0], np.arange(per_chunk * whole))
        else:
            assert data == {}
        with AnyReader([bag]) as reader:              # a complete bag for an independent reader
            assert reader.message_count == count


def test_recover_a_bag_closed_but_for_its_metadata(tmp_path):
    """A complete MCAP file (summary and footer written) without metadata.yaml: every message
    comes back once, though the summary repeats the schemas and channels."""
    src = tmp_path / 'src'
    with BagWriter(src) as bag:
        bag.joint_states('/joint_states', np.arange(50) * 0.004, JOINTS, np.arange(150.0).reshape(50, 3))
    (src / 'metadata.yaml').unlink()
    assert recover_bag(src) == 50
    assert np.array_equal(read_bag(src)['/joint_states'].position, np.arange(150.0).reshape(50, 3))


def _unfinished_mcap(path: Path, msgdef: bytes, payloads: list[bytes]) -> None:
    """An MCAP file written by the mcap package (unchunked), never finished: a type that only
    the file defines (cdsm_test/msg/Pair), as another writer would leave it."""
    from mcap.writer import Writer as McapWriter
    path.mkdir()
    with open(path / f'{path.name}.mcap', 'wb') as f:
        writer = McapWriter(f, use_chunking=False)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('cdsm_test/msg/Pair', 'ros2msg', msgdef)
        channel = writer.register_channel('/pair', 'cdr', schema, {'offered_qos_profiles': ''})
        for i, data in enumerate(payloads):
            writer.add_message(channel, log_time=i * 1000, data=data, publish_time=i * 1000)


def test_recover_a_type_only_the_bag_defines_and_name_the_file_when_it_cannot(tmp_path):
    # CDR of float64 a, float64 b: encapsulation header (little endian), then the two doubles
    payloads = [b'\x00\x01\x00\x00' + np.array([i, -i], '<f8').tobytes() for i in range(5)]
    _unfinished_mcap(tmp_path / 'own', b'float64 a\nfloat64 b\n', payloads)
    assert recover_bag(tmp_path / 'own') == 5
    pair = read_bag(tmp_path / 'own')['/pair']
    assert [(m.a, m.b) for m in pair.messages] == [(float(i), float(-i)) for i in range(5)]
    _unfinished_mcap(tmp_path / 'bad', b'not a message definition ]]\n', payloads)
    with pytest.raises(BagError, match=r'bad\.mcap: cannot recover'):
        recover_bag(tmp_path / 'bad')
    assert (tmp_path / 'bad' / 'bad.mcap').exists() and not (tmp_path / 'bad' / 'metadata.yaml').exists()


WRITER_SCRIPT = r'''
import sys, time
from cdsm_core.io.bag_writer import BagWriter
bag = BagWriter(sys.argv[1]).open()
k = 0
while True:
    bag.joint_state('/joint_states', k * 0.004, ['j'], [float(k)])
    k += 1
    if k % 250 == 0:
        bag.flush()
        print(k, flush=True)
    time.sleep(0.0005)
'''


def test_sigkill_of_a_writing_process_leaves_a_recoverable_bag(tmp_path):
    path = tmp_path / 'killed'
    proc = subprocess.Popen([sys.executable, '-c', WRITER_SCRIPT, str(path)], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, 'PYTHONPATH': str(ROOT)})
    try:
        flushed = 0
        while flushed < 750:
            line = proc.stdout.readline()
            assert line, 'writer died'
            flushed = int(line)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    recovered = recover_bag(path)
    assert recovered >= flushed
    js = read_bag(path)['/joint_states']
    assert np.array_equal(js.position[:, 0], np.arange(len(js)))


def test_import_loads_no_ros_module():
    code = ('import sys, cdsm_core, cdsm_core.io.topics, cdsm_core.io.bag_format, cdsm_core.io.cdr, '
            'cdsm_core.io.bag_writer, cdsm_core.io.bag_reader, cdsm_core.io.bag_recovery, cdsm_core.io.analysis\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rpyutils", "rosidl_runtime_py") '
            'or m.split(".")[0].endswith("_msgs") or m.startswith("rosidl")]\n'
            'print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            env={**os.environ, 'PYTHONPATH': str(ROOT)})
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_10s_run_written_one_at_a_time_and_batched_reads_back_whole(tmp_path):
    """A 10 s run at 250 Hz (10 topics, 25k messages) one message at a time, then batched:
    every message reads back.  The times are printed; speed is bench/'s job, not a test's."""
    n = 2500
    t = np.arange(n) * 0.004
    q, c = np.ones(3), np.ones(6)
    state = {'sigma_q': q, 'pi_hat': np.ones(13), 'zeta_hat': 1.0, 'status': 0}
    start = time.perf_counter()
    with BagWriter(tmp_path / 'single') as bag:
        for k in range(n):
            tk = t[k]
            bag.joint_state('/joint_states', tk, JOINTS, q, q)
            bag.joint_state('/cable_tensions', tk, CABLES, effort=c)
            bag.joint_state('/motor_states', tk, CABLES, c, c, c)
            bag.joint_trajectory('/joint_reference', tk, JOINTS, q, q, q)
            bag.joint_trajectory('/tension_setpoint', tk, CABLES, c, c)
            bag.joint_state('/motor_command', tk, CABLES, effort=c)
            bag.pose('/end_effector', tk, q)
            bag.pose('/end_effector_reference', tk, q)
            bag.named_values('/high_level_controller/state', tk, state)
            bag.named_values('/low_level_controller/state', tk, {'e': c})
    single = time.perf_counter() - start
    start = time.perf_counter()
    ones3, ones6 = np.ones((n, 3)), np.ones((n, 6))
    with BagWriter(tmp_path / 'batch') as bag:
        bag.joint_states('/joint_states', t, JOINTS, ones3, ones3)
        for topic in ('/cable_tensions', '/motor_states', '/motor_command'):
            bag.joint_states(topic, t, CABLES, effort=ones6)
        bag.joint_trajectories('/joint_reference', t, JOINTS, ones3, ones3, ones3)
        bag.joint_trajectories('/tension_setpoint', t, CABLES, ones6, ones6)
        bag.poses('/end_effector', t, ones3)
        bag.poses('/end_effector_reference', t, ones3)
        bag.named_values_batch('/high_level_controller/state', t, {'sigma_q': ones3, 'pi_hat': np.ones((n, 13))})
        bag.named_values_batch('/low_level_controller/state', t, {'e': ones6})
    batch = time.perf_counter() - start
    start = time.perf_counter()
    data = read_bag(tmp_path / 'single')
    read = time.perf_counter() - start
    assert sum(len(v) for v in data.values()) == 25_000
    print(f'\n25k messages: {single:.3f} s one at a time, {batch:.3f} s batched; read {read:.3f} s')
