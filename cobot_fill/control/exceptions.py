"""Named errors of the control layer."""


class ControlError(RuntimeError):
    """The controller cannot produce a safe torque (e.g. a non-finite state or result)."""


class GainError(ValueError):
    """A stiffness or damping matrix is not symmetric positive definite, or not finite."""
