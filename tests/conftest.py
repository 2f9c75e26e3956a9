"""Fixtures shared by the test modules."""
import pytest


@pytest.fixture
def domain(request):
    """A ROS domain id from the module's ``TEST_DOMAINS``, held by a lock file (the mission
    runner's ``pick_domain``) so concurrent runs of the suite keep apart."""
    from uav_coverage_tools.runner.ros_processes import pick_domain

    d = pick_domain({}, ids=request.module.TEST_DOMAINS)
    yield d
    d.release()
