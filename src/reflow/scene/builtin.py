"""Built-in scenes."""

from __future__ import annotations

from ..sim import Params, Simulation

GREEN = (0.15, 0.85, 0.3)
BLUE = (0.15, 0.35, 1.0)


def two_sources(width: int = 256, height: int = 192, params: Params | None = None, **kwargs) -> Simulation:
    """The thesis's experiment: a green and a blue source jet towards each other into a closed box.

    The sources sit at 60 % of the height, 15 % from each side, with a radius of
    2.5 % of the smaller side (at least 1.5 cells); each fills its cells to the rest
    density every step and gives them a horizontal speed of 2/3 of the speed limit.
    """
    sim = Simulation(width, height, params, **kwargs)
    p = sim.params
    radius = max(1.5, 0.025 * min(width, height))
    speed = 2.0 / 3.0 * p.max_speed
    y = 0.6 * height
    sim.add_source((0.15 * width, y), radius, velocity=(speed, 0.0), colour=GREEN, density=p.rest_density)
    sim.add_source((0.85 * width, y), radius, velocity=(-speed, 0.0), colour=BLUE, density=p.rest_density)
    return sim
