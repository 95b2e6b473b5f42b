"""The topic contract (cdsm_core/io/topics.py) against what holds it to account: the user
guide's Topics table, README's nodes-and-topics table, a headless bag (cdsm sim's writer), the reference bags recorded from the ROS
graph (what the nodes publish), and the recorder-side checks that must be able to fail."""
import re
from pathlib import Path

import numpy as np
import pytest

from cdsm_core.io import topics as T
from cdsm_core.io.bag_reader import read_bag
from cdsm_core.io.bag_writer import BagWriter
from cdsm_core.sim import experiment, recording

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
REFERENCE = ROOT / 'bags' / 'reference'


def _guide_topics() -> dict[str, str]:
    """docs/GUIDE.md's "Topics" table: first column (relative name in backticks) -> type column."""
    text = (ROOT / 'docs' / 'GUIDE.md').read_text()
    section = text.split('\n## Topics\n', 1)[1].split('\n#', 1)[0]
    rows = {}
    for line in section.splitlines():
        match = re.match(r'^\| `([^`]+)` \| ([\w/]+)', line)
        if match:
            rows[match.group(1)] = match.group(2)
    return rows


def test_guide_table_and_the_contract_name_the_same_topics_and_types():
    rows = _guide_topics()
    assert rows, 'no Topics table found in docs/GUIDE.md'
    covered = set()
    for name, readme_type in rows.items():
        if name in (T.STATE, T.GAINS):   # one row for every node's ~/state (~/gains)
            matches = [t for t in T.TOPICS.values() if t.name.endswith(name[1:])]
        else:
            matches = [T.TOPICS.get(name if name.startswith('/') else '/' + name)]
        assert matches and None not in matches, f'docs/GUIDE.md topic {name} is not in cdsm_core/io/topics.py'
        for topic in matches:
            package, _, kind = topic.msgtype.split('/')
            assert readme_type == f'{package}/{kind}', (name, readme_type, topic.msgtype)
            covered.add(topic.name)
    assert covered == set(T.TOPICS), f'not in docs/GUIDE.md: {sorted(set(T.TOPICS) - covered)}'


def _readme_node_topics() -> set[str]:
    """Every backticked topic name in README's "Nodes and topics" table (services left out),
    as the absolute name a node's relative one resolves to (``~/x`` of every node)."""
    text = (ROOT / 'README.md').read_text()
    section = text.split('\n## Nodes and topics\n', 1)[1].split('\n## ', 1)[0]
    names = set()
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) != 4 or not cells[0].startswith('`') and cells[0] != 'every node':
            continue
        node = cells[0].strip('`')
        for cell in cells[2:]:
            for name in re.findall(r'`([^`]+)`', cell.split('services')[0]):
                names.add(name if name.startswith('/') else '/' + name if not name.startswith('~')
                          else f'/{node}/{name[2:]}' if node != 'every node' else name)
    return names


def test_readme_nodes_table_names_only_contract_topics_and_all_of_them():
    names = _readme_node_topics()
    assert names, 'no Nodes and topics table found in README.md'
    per_node = {name for name in names if name.startswith('~/')}
    absolute = names - per_node
    assert absolute <= set(T.TOPICS), f'README names topics not in the contract: {sorted(absolute - set(T.TOPICS))}'
    # ~/state, ~/gains under "every node" or a node stand for each node's own
    covered = absolute | {t for t in T.TOPICS for name in per_node if t.endswith(name[1:])}
    assert covered == set(T.TOPICS), f'not in README: {sorted(set(T.TOPICS) - covered)}'


def test_names_as_nodes_give_them():
    assert T.relative(T.JOINT_STATES) == 'joint_states'
    assert T.relative(T.COMMAND_RECEIPTS) == 'hardware_node/command_receipts'
    assert T.private(T.COMMAND_RECEIPTS) == '~/command_receipts'
    assert T.private(T.HIGH_STATE) == T.STATE
    with pytest.raises(KeyError, match='topics.py'):
        T.relative('/joint_state')              # a typo is an error, not a new topic
    with pytest.raises(KeyError, match='not a private topic'):
        T.private(T.JOINT_STATES)


def test_a_headless_bag_keeps_the_contract(tmp_path):
    files = experiment.ExperimentFiles(CONFIG / 'robot.yaml', CONFIG / 'experiment.yaml',
                                       CONFIG / 'controllers.yaml', CONFIG / 'plant.yaml')
    rec = experiment.run_law('theorem1', files, duration=0.1, truth=True)
    data = read_bag(recording.write_bag(rec, tmp_path / 'bag'))
    assert set(data) <= set(T.TOPICS), sorted(set(data) - set(T.TOPICS))
    assert T.layout_problems(data) == []
    # what the contract fills is there, one value per name
    assert data[T.JOINT_STATES].position.shape == (len(rec.t), len(rec.joint_names))
    assert data[T.TENSION_SETPOINT].velocity.shape[1] == len(rec.cable_names)
    # the plant's truth, as the graph's hardware publishes it: exact, so not the encoders' q
    truth = data[T.TRUTH].position
    assert truth.shape == (len(rec.t), len(rec.joint_names))
    assert np.array_equal(truth, np.array(rec.q_true))
    assert 0.0 < np.abs(truth - data[T.JOINT_STATES].position).max() < 1e-3
    assert np.array_equal(data[T.TRUTH_TENSIONS].effort, np.array(rec.tau0_true))


@pytest.mark.parametrize('law', ['theorem1', 'theorem2', 'pid'])
def test_the_recorded_graph_keeps_the_contract(law):
    """The reference bags were recorded from the nodes: their topics, types and layouts."""
    data = read_bag(REFERENCE / law)
    assert set(data) <= set(T.TOPICS), sorted(set(data) - set(T.TOPICS))
    assert T.layout_problems(data) == []


def test_layout_problems_name_what_breaks_the_contract(tmp_path):
    t = np.arange(5) * 0.004
    with BagWriter(tmp_path / 'bad') as bag:
        bag.joint_states(T.JOINT_STATES, t, ['joint_1'], np.zeros((5, 1)), effort=np.zeros((5, 1)))
        bag.joint_states(T.CABLE_TENSIONS, t, ['cable_1'], np.zeros((5, 1)))
        bag.poses(T.MOTOR_COMMAND, t, np.zeros((5, 3)))
        bag.joint_states('/not_in_the_contract', t, ['x'], np.zeros((5, 1)))
    problems = T.layout_problems(read_bag(tmp_path / 'bad'))
    assert sorted(problems) == sorted([
        '/joint_states: velocity is empty, the contract fills it (q\' [rad/s])',
        '/joint_states: effort is filled, the contract leaves it empty',
        "/cable_tensions: velocity is empty, the contract fills it (its rate l' = (dl/dq) q' [m/s])",
        '/cable_tensions: effort is empty, the contract fills it (measured input tension tau0 [N])',
        f'/motor_command: type {T.POSE_STAMPED}, the contract says {T.JOINT_STATE}',
    ])
