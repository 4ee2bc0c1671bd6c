"""unified: a real-time unified particle physics engine on Taichi (after Macklin et al. 2014).

    import unified as u
    u.init(arch="cpu")
    scene = u.Scene(radius=0.02)
    scene.add_particle_block((0, 0.5, 0), (0.4, 0.9, 0.4))
    scene.add_plane()
    world = scene.build()
    world.step(60)
"""
__version__ = "0.1.0"

import os as _os

_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")   # keep stdout for our own output

from .constraints.base import Constraint, ScalarConstraint
from .constraints.cloth import ramp
from .constraints.distance import DistanceConstraints
from .demos import ASSET_DIR
from .export import Exporter
from .fields import Attractor, Drag, ForceField, Gravity, Turbulence, Vortex, Wind
from .geometry import TriangleMesh, icosphere, load_obj
from .integrators import INTEGRATORS
from .launch import kernel
from .materials import HerschelBulkley, NeoHookean
from .build_rigid import Box, Capsule, Sphere
from .build_rod import helix, straight_rod
from .runtime import init
from .scene import Handle, Scene
from .sound import RodSound
from .state import StateError
from .stats import SimulationError
from .world import World

__all__ = ["init", "Scene", "World", "Handle", "Constraint", "ScalarConstraint",
           "DistanceConstraints", "SimulationError", "StateError", "Exporter", "Box",
           "Sphere", "Capsule", "RodSound", "NeoHookean", "HerschelBulkley",
           "straight_rod", "helix", "TriangleMesh", "icosphere", "load_obj",
           "ramp", "ForceField", "Gravity", "Wind", "Drag", "Vortex", "Attractor",
           "Turbulence", "INTEGRATORS", "ASSET_DIR", "kernel", "__version__"]
