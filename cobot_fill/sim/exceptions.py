"""Named errors of the simulation layer."""


class SimError(RuntimeError):
    """The simulation cannot continue as asked."""


class NonFiniteTorqueError(SimError, ValueError):
    """A torque command contained NaN or inf; it was refused and the last safe command is kept."""
