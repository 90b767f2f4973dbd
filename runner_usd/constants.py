"""Physical constants shared by the model, the fitness and the gait metrics (one home each)."""

__all__ = ["STANDARD_GRAVITY"]

STANDARD_GRAVITY = 9.81  # m/s², magnitude of the acceleration of gravity
