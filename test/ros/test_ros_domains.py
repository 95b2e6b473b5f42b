"""The ROS_DOMAIN_ID allocator of the graph tests."""
import socket

from ros_domains import claim_domain


def test_two_claims_never_share_a_domain():
    first, a = claim_domain()
    second, b = claim_domain()
    try:
        assert first != second
    finally:
        a.close()
        b.close()


def test_a_domain_someone_else_uses_is_skipped():
    first, a = claim_domain()
    a.close()
    # a participant of someone else's on that domain: its discovery port bound
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(('127.0.0.1', 7400 + 250 * first + 10))
        second, b = claim_domain()
        b.close()
        assert second != first
    finally:
        sock.close()
