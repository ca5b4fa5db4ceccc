"""The offline simulator: input profiles, scenario files, simulation runs and figures.

No module of this layer imports rclpy.
"""
