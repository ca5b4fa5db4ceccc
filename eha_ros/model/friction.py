"""Coulomb dry friction with load-dependent level, and Borello's stick-slip cases (block 6).

``friction_level`` is Borello & Dalla Vedova's law (eqs. 6-7): the level for motion, or
impending motion, in one direction under the load TLD, through the efficiencies EtOJ and
EtAJ (``EtAJ <= 0``: self-locking). Both models take the same friction cases
(``friction_case``: stays stuck, breaks away, keeps moving), given the speed omega they
hold (the second-order model's state, the first-order model's memory of the previous
step) and the active torque Tact, and both stop the motion where the new speed would
change sign (``must_stop``). The law: docs/model.md, "Friction"; the cases in each model:
docs/discretisation.md.
"""

from ._jit import njit

__all__ = ['friction_case', 'friction_level', 'must_stop']


@njit
def friction_level(direction: float, base_level: float, load_torque: float,
                   opposing_efficiency: float, aiding_efficiency: float) -> tuple:
    """Return ``(FR(d, T0) [N*m], aiding: bool)`` for direction d and base level T0 [N*m].

    ``aiding`` is True when the load acts in the direction of the (impending) motion.
    """
    if load_torque * direction > 0.0:
        return base_level + (1.0 / opposing_efficiency - 1.0) * abs(load_torque), False
    return (base_level + (1.0 - aiding_efficiency) * abs(load_torque),
            load_torque * direction < 0.0)


@njit
def friction_case(velocity: float, active_torque: float, load_torque: float,
                  static_friction: float, dynamic_friction: float, opposing_efficiency: float,
                  aiding_efficiency: float) -> tuple:
    """Return ``(TFR [N*m], stuck: bool, aiding: bool)``, Borello's stick-slip case.

    ``velocity`` is omega [rad/s] before the step, ``active_torque`` Tact [N*m] (only
    used at standstill), ``load_torque`` TLD [N*m], then TFRs0, TFRd0, EtOJ and EtAJ.
    ``stuck`` means friction holds: TFR = Tact, so the shaft stays still.
    """
    if velocity == 0.0:
        direction = (1.0 if active_torque > 0.0 else -1.0 if active_torque < 0.0
                     else 0.0)
        static, aiding = friction_level(direction, static_friction, load_torque,
                                        opposing_efficiency, aiding_efficiency)
        if abs(active_torque) <= static:
            return active_torque, True, aiding
        return static * direction, False, aiding
    direction = 1.0 if velocity > 0.0 else -1.0
    dynamic, aiding = friction_level(direction, dynamic_friction, load_torque,
                                     opposing_efficiency, aiding_efficiency)
    return dynamic * direction, False, aiding


@njit
def must_stop(new_velocity: float, velocity: float) -> bool:
    """Return True where omega would change sign over a step: dry friction stops it at 0."""
    return velocity != 0.0 and new_velocity * velocity < 0.0
