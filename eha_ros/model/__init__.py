"""The actuator physics: parameters, the blocks, the first- and second-order models, the fleet.

No module of this layer imports rclpy.
"""
