"""The file formats: CDR encoding, MCAP bag writing, the run-file format, recorder and replay.

The container (``mcap_bag``) is kept apart from the ROS message encoding (``cdr``). No
module of this layer imports rclpy.
"""
