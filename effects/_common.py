"""Small helpers shared by the presets."""


def fresh(integrator):
    """A new integrator of the same kind (multi-stage integrators hold per-simulation buffers,
    so a preset with several simulations needs one each), or None."""
    return None if integrator is None else type(integrator)(**_settings(integrator))


def _settings(integrator) -> dict:
    return {"iterations": integrator.iterations} if hasattr(integrator, "iterations") else {}
