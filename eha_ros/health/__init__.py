"""Prognostics: the actuator's degradations estimated from a measured response.

No rclpy here (the layer sits above ``sim``): reading a measured run (``measured``),
the simulation-based fit of the catalogue's degradations with the candidates evaluated
as one fleet (``identification``), the healthy ranges and verdicts (``verdicts``), and a
degradation as a NASA ProgPy model (``progpy_model``). scipy and cma are imported only
by ``identification``, progpy only by ``progpy_model``. docs/prognostics.md.
"""
