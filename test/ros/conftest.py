"""Fixtures of the ROS-layer tests."""

import pytest
import rclpy
from rclpy.context import Context
import ros_helpers  # noqa: F401  (isolates the session's ROS domain)


@pytest.fixture
def context():
    """Give the test an rclpy context of its own, shut down after it."""
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
