"""The rclpy message class of a ROS type name (``pkg/msg/Type``)."""

import importlib

__all__ = ['message_class']


def message_class(msg_type: str):
    """Return the rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msg_type.split('/')
    return getattr(importlib.import_module(package + '.msg'), name)
