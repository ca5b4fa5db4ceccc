"""The aircraft loop: JSBSim flight dynamics, hinge loads and a flight-control law (no rclpy).

The layer between the offline simulator and ROS (docs/architecture.md, docs/flight.md).
"""
