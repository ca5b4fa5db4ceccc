"""Prognostics: the actuator's degradations estimated from a measured response.

No rclpy here (the layer sits above ``sim``): reading a measured run (``measured``),
the simulation-based fit of the catalogue's degradations with the candidates evaluated
as one fleet (``identification``), and the healthy ranges and verdicts (``verdicts``).
scipy is imported only by ``identification``. docs/prognostics.md.
"""
