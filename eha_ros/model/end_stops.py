"""End-of-travel stops (block 7): ``theta in [-THM, THM]``, speed into a stop zeroed."""

from ._jit import njit

__all__ = ['apply_end_stops']


@njit
def apply_end_stops(angle: float, velocity: float, travel_limit: float) -> tuple:
    """Return ``(theta [rad], omega [rad/s], contact: -1, 0 or +1)`` after the stops act."""
    if angle >= travel_limit:
        return travel_limit, (0.0 if velocity > 0.0 else velocity), 1
    if angle <= -travel_limit:
        return -travel_limit, (0.0 if velocity < 0.0 else velocity), -1
    return angle, velocity, 0
