"""Small helpers shared by the presets."""

from fx.integrators import INTEGRATORS


def fresh(integrator):
    """A new integrator of the same kind (multi-stage integrators hold per-simulation buffers,
    so a preset with several simulations needs one each), or None."""
    return None if integrator is None else type(integrator)(**_settings(integrator))


def _settings(integrator) -> dict:
    return {"iterations": integrator.iterations} if hasattr(integrator, "iterations") else {}


def choice(integrator, default: str, substeps="auto") -> dict:
    """integrator= and substeps= for a preset's Simulation: a fresh copy of the caller's integrator
    with automatic substeps, or the preset's own choice (its INTEGRATOR and SUBSTEPS, which
    `fx bench` checks are the cheapest that meet its TOLERANCE_M at its frame rate)."""
    if integrator is None:
        return {"integrator": INTEGRATORS[default](), "substeps": substeps}
    return {"integrator": fresh(integrator), "substeps": "auto"}


def simulation(particles, forces, dt, integrator, default: str, substeps="auto", **options):
    """A preset's Simulation with choice(): where the preset's own SUBSTEPS is a count, it is the
    floor of automatic substeps (min_substeps), so they still rise to the stability bound whenever
    the parameters, or particles born later, make the scene stiffer than the defaults it was
    chosen for: a preset never runs beyond its stability bound."""
    import fx

    floor = int(substeps) if integrator is None and substeps != "auto" else 1
    return fx.Simulation(particles, forces=forces, dt=dt, **choice(integrator, default, "auto"), min_substeps=floor,
                         **options)
