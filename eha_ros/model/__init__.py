"""The actuator physics: parameters, blocks, first- and second-order models, fleet, faults.

``runnable.check_runnable(model_name, params, dt)`` tells a caller whether a model can run
a parameter set at a step, by the rules (``limits``) every model applies when built or
given new parameters. No module of this layer imports rclpy.
"""
