"""The ROS layer: the emulator node, clock stepping, diagnostics and the players.

Kept thin: the physics, the formats and the recorder live in the layers below.
"""
