"""Coulomb dry friction with load-dependent level: aiding and opposing efficiencies.

Borello & Dalla Vedova's law (eqs. 6-7): for motion, or impending motion, in direction
``d = +-1`` with base level T0 (static TFRs0 or dynamic TFRd0) under load TLD (positive
resists positive rotation)::

    FR(d, T0) = T0 + (1/EtOJ - 1)*|TLD|   if TLD*d > 0   (opposing load)
              = T0 + (1 - EtAJ)*|TLD|     otherwise      (aiding load)

With ``EtAJ <= 0`` the friction an aiding load adds is at least ``|TLD|``: the load alone
can never back-drive the actuator (irreversibility, self-locking).
"""

__all__ = ['friction_level']


def friction_level(direction, base_level, load_torque, opposing_efficiency, aiding_efficiency):
    """Return ``(FR(d, T0) [N*m], aiding: bool)`` for direction d and base level T0 [N*m].

    ``aiding`` is True when the load acts in the direction of the (impending) motion.
    """
    if load_torque * direction > 0.0:
        return base_level + (1.0 / opposing_efficiency - 1.0) * abs(load_torque), False
    return (base_level + (1.0 - aiding_efficiency) * abs(load_torque),
            load_torque * direction < 0.0)
