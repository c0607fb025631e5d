"""Pictures of recorded instants: the MuJoCo scene posed as the bag says, rendered offscreen.

Rendering happens after the run, in the harness, never in the simulator node: an OSMesa frame
takes 0.3-2 s, which would stall the 1 kHz loop. The world is rebuilt from the scenario's
simulator parameters and scene, posed at the recorded joint positions and phantom
displacement nearest to the instant, and drawn from the scene's fixed camera.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lwr_sim.render import WorldRenderer
from lwr_sim.scene import Scene, load_scene
from lwr_sim.sim_parameters import SCHEMA as SIM_SCHEMA
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World
from saip_experiments.analysis import Series
from saip_experiments.scenario import Scenario


def world_of(scenario: Scenario) -> World:
    """The simulated world a scenario ran in (its lwr_sim parameters and scene)."""
    names = {s.name for s in SIM_SCHEMA.specs}
    params = SimParameters.from_mapping({k: v for k, v in scenario.sim.items() if k in names})
    scene = load_scene(params.scene_file) if params.scene_file else Scene()
    return World(params, scene)


def render_instant(world: World, series: dict[str, Series], t: float, path: Path,
                   width: int = 640, height: int = 480) -> Path:
    """Render the recorded state nearest to time t [s] into a PNG file."""
    joints = series["/joint_states"]
    q = joints["position"][joints.at(t)]
    displacement = None
    contact = series.get("/lwr_sim/contact_status")
    if contact is not None:
        i = contact.at(t)
        displacement = np.array([contact[f"phantom_displacement.{a}"][i] for a in "xyz"])
    world.show(q, displacement)
    with WorldRenderer(world, width, height) as renderer:
        return renderer.save_png(path)
