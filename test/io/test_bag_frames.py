"""What a headless bag gives a 3D viewer with no graph running, read back with rosbags'
AnyReader (an independent reader): /robot_description (the URDF, latched), /tf placing the
plug where /end_effector says to 1e-9 m, /tf_static with the attachment frames, cable length
and rate in cable_tensions, and the custom data naming law, commit and configs."""
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability

from cdsm_core import load_robot
from cdsm_core.io import topics as T
from cdsm_core.io.provenance import config_digest
from cdsm_core.model import urdf as U
from cdsm_core.sim import experiment, recording

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    files = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                       CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
    rec = experiment.run_law('theorem1', files, duration=0.4)
    return recording.write_bag(rec, tmp_path_factory.mktemp('frames') / 'bag'), files


def _messages(path, topic):
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        assert conns, f'{topic} not in the bag'
        return conns[0], [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(conns)]


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_tf_places_the_plug_where_end_effector_says(bag):
    path, _ = bag
    _, tfs = _messages(path, T.TF)
    _, poses = _messages(path, T.END_EFFECTOR)
    pose_at = {_ns(m.header.stamp): m.pose for _, m in poses}
    assert len(tfs) == len(poses) > 50
    worst = 0.0
    for _, msg in tfs:
        by_child = {t.child_frame_id: t for t in msg.transforms}
        assert set(by_child) == {'link_1', 'link_2', 'link_3', U.PLUG}
        frame, placement = U.PLUG, pin.SE3.Identity()
        chain = []
        while frame != U.BASE:                     # walk up from the plug, by parent names
            t = by_child[frame]
            chain.append(t)
            frame = t.header.frame_id
        for t in reversed(chain):
            tr, r = t.transform.translation, t.transform.rotation
            placement = placement * pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).matrix(),
                                            np.array([tr.x, tr.y, tr.z]))
        stamp = _ns(msg.transforms[0].header.stamp)
        assert all(_ns(t.header.stamp) == stamp for t in msg.transforms)
        p = pose_at[stamp].position
        worst = max(worst, float(np.max(np.abs(placement.translation - [p.x, p.y, p.z]))))
    assert worst < 1e-9, worst


def test_robot_description_and_static_frames(bag):
    path, _ = bag
    robot = load_robot(CONFIG / 'robot.yaml')
    conn, described = _messages(path, T.ROBOT_DESCRIPTION)
    assert len(described) == 1 and described[0][1].data == U.urdf(robot)
    assert conn.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
    model = pin.buildModelFromXML(described[0][1].data)
    q = np.array([0.3, -0.8, 0.5])
    np.testing.assert_allclose(np.triu(pin.crba(model, model.createData(), q)),
                               np.triu(robot.mass_matrix(q)), atol=1e-12)
    conn, static = _messages(path, T.TF_STATIC)
    assert conn.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
    children = {t.child_frame_id: t.header.frame_id for t in static[0][1].transforms}
    assert children['cable_1_point_1'] == 'base' and children['cable_6_point_6'] == 'link_3'
    assert len(children) == robot.cables.n_points


def test_cable_tensions_carry_length_and_rate(bag):
    path, _ = bag
    robot = load_robot(CONFIG / 'robot.yaml')
    _, joints = _messages(path, T.JOINT_STATES)
    _, cables = _messages(path, T.CABLE_TENSIONS)
    assert len(joints) == len(cables)
    for (_, js), (_, ct) in list(zip(joints, cables))[::20]:
        lengths, dl_dq, _ = robot.cable_terms(np.asarray(js.position))
        np.testing.assert_allclose(ct.position, robot.cable_lengths(np.asarray(js.position)), atol=1e-12)
        np.testing.assert_allclose(ct.velocity, dl_dq @ np.asarray(js.velocity), atol=1e-12)
        assert len(ct.effort) == robot.m


def test_custom_data_names_law_commit_and_configs(bag):
    path, files = bag
    custom = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']['custom_data']
    assert custom['cdsm.law'] == 'theorem1' and custom['cdsm.source'] == 'headless'
    assert len(custom['cdsm.commit'].split('-')[0]) in (40, len('unknown'))
    assert custom['cdsm.config_sha256'] == config_digest([files.robot, files.experiment, files.controllers,
                                                          files.plant])


def test_tf_template_is_byte_identical_to_rosbags():
    from cdsm_core.io.bag_format import typestore
    from cdsm_core.io.cdr import tf_template

    ts = typestore()
    types = ts.types
    pairs = [('base', 'link_1'), ('link_1', 'a_much_longer_frame_name'), ('x', 'plug')]
    rng = np.random.default_rng(2)
    for ns in (0, 1_700_000_000_123_456_789, 4_000_001):
        rows = rng.normal(size=(3, 7))
        sec, nsec = divmod(ns, 1_000_000_000)
        msg = types[T.TF_MESSAGE](transforms=[types['geometry_msgs/msg/TransformStamped'](
            header=types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                                frame_id=p),
            child_frame_id=c,
            transform=types['geometry_msgs/msg/Transform'](
                translation=types['geometry_msgs/msg/Vector3'](x=r[0], y=r[1], z=r[2]),
                rotation=types['geometry_msgs/msg/Quaternion'](x=r[3], y=r[4], z=r[5], w=r[6])))
            for (p, c), r in zip(pairs, rows)])
        assert tf_template(pairs).one(ns, rows.tolist()) == bytes(ts.serialize_cdr(msg, T.TF_MESSAGE))
