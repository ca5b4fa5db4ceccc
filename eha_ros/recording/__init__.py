"""The file formats: CDR encoding, MCAP bag writing, the run-file format, recorder and replay.

The container (``mcap_writer``, ``mcap_reader``) is kept apart from the ROS message
encoding (``cdr``) and type definitions (``ros_types``). No module of this layer imports
rclpy. See docs/recording.md and docs/run_file.md.
"""
