"""The ROS_DOMAIN_ID allocator of the graph tests."""
from ros_domains import claim_domain


def test_two_claims_never_share_a_domain():
    first, a = claim_domain()
    second, b = claim_domain()
    try:
        assert first != second
    finally:
        a.close()
        b.close()
    again, c = claim_domain()          # released on close
    c.close()
    assert again == min(first, second)
