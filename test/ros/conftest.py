"""Fixtures of the tests that start ROS processes: ``ros_domain`` (per test) and
``module_ros_domain`` (per module), a ROS_DOMAIN_ID held for that long (ros_domains.py)."""
import pytest
from ros_domains import claim_domain


@pytest.fixture
def ros_domain():
    domain, handle = claim_domain()
    yield domain
    handle.close()


@pytest.fixture(scope='module')
def module_ros_domain():
    domain, handle = claim_domain()
    yield domain
    handle.close()
