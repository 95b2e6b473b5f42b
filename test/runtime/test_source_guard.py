"""The expected-source decision (cdsm_core.runtime.source_guard), on a graph the test writes."""
from cdsm_core.runtime.source_guard import Publisher, SourceGuard

HARDWARE = Publisher('hardware_node', '/', b'\x01' * 16)
ROGUE = Publisher('rogue', '/', b'\x02' * 16)


class Graph:
    def __init__(self, *publishers):
        self.publishers = list(publishers)

    def __call__(self):
        return list(self.publishers)

    def count(self):
        return len(self.publishers)


class Clock:
    def __init__(self):
        self.ns = 10**12

    def __call__(self):
        return self.ns


def guard_for(graph, clock=None, **kwargs):
    return SourceGuard('/joint_states', 'hardware_node', '/', graph, graph.count, clock=clock or Clock(),
                       count_every=0.0, **kwargs)


def info(seq):
    return {'publication_sequence_number': seq}


def test_the_source_alone_is_accepted_and_an_unlisted_one_is_not():
    graph = Graph()
    guard = guard_for(graph)
    assert guard.check(info(1)) == 'unknown_publisher'       # nothing listed yet
    graph.publishers.append(HARDWARE)
    assert all(guard.check(info(k)) is None for k in range(2, 100))


def test_a_rogue_writer_beside_the_source_is_refused_and_the_source_goes_on():
    graph = Graph(HARDWARE)
    guard = guard_for(graph)
    for k in range(1, 1001):
        assert guard.check(info(k)) is None
    graph.publishers.append(ROGUE)                           # a new writer numbers from 1
    refused = accepted = 0
    for k in range(1, 501):
        refused += guard.check(info(k)) == 'foreign_sequence'     # the rogue's k-th message
        accepted += guard.check(info(1000 + k)) is None           # the source's next one
    assert refused == 500 and accepted == 500
    assert 'rogue' in guard.describe()
    graph.publishers.remove(ROGUE)
    assert guard.check(info(1501)) is None and guard.describe() == ''


def test_a_writer_far_ahead_of_the_source_is_refused():
    graph = Graph(HARDWARE, ROGUE)
    guard = guard_for(graph, max_jump=2500)
    graph.publishers.remove(ROGUE)
    guard.check(info(10))
    graph.publishers.append(ROGUE)
    assert guard.check(info(10 + 2501)) == 'foreign_sequence'
    assert guard.check(info(11)) is None


def test_a_number_that_goes_back_before_the_graph_lists_the_writer_is_refused_then_a_restart_is_learned():
    graph, clock = Graph(HARDWARE), Clock()
    guard = guard_for(graph, clock)
    for k in range(1, 200):
        guard.check(info(k))
    assert guard.check(info(3)) == 'foreign_sequence'        # just after the source's last: not it
    clock.ns += 2 * 10**9                                    # the source silent for 2 s, then from 1
    assert guard.check(info(1)) is None and guard.restarts == 1
    assert guard.check(info(2)) is None


def test_several_sources_without_sequences_for_the_trajectory():
    planner = Publisher('my_planner', '/', b'\x03' * 16)
    graph = Graph(Publisher('trajectory_publisher', '/', b'\x04' * 16), planner)
    guard = SourceGuard('/joint_trajectory', ('trajectory_publisher', 'my_planner'), '/', graph, graph.count,
                        sequence=False, count_every=0.0)
    assert guard.check(info(5)) is None and guard.check(info(1)) is None
    graph.publishers.append(ROGUE)
    assert guard.check(info(7)) == 'second_publisher'
    assert guard.refused == {'second_publisher': 1}


def test_a_publisher_listed_before_its_name_is_known_is_learned_when_it_is():
    unknown = Publisher('_NODE_NAME_UNKNOWN_', '_NODE_NAMESPACE_UNKNOWN_', HARDWARE.gid)
    graph, clock = Graph(unknown), Clock()
    guard = guard_for(graph, clock)
    assert guard.check(info(None)) == 'unknown_publisher'
    graph.publishers[0] = HARDWARE           # the same writer, its name now known: the count stays 1
    assert guard.check(info(None)) == 'unknown_publisher'      # not read again yet
    clock.ns += 200_000_000
    assert guard.check(info(None)) is None


def test_the_count_is_taken_at_most_every_count_every():
    graph, clock = Graph(HARDWARE), Clock()
    calls = []
    guard = SourceGuard('/joint_states', 'hardware_node', '/', graph, lambda: calls.append(1) or graph.count(),
                        clock=clock, count_every=0.01)
    for _ in range(50):
        guard.check(info(None))
        clock.ns += 1_000_000                  # 1 ms apart
    assert 5 <= len(calls) <= 6
