"""Distance constraints: C(p0, p1) = |p0 - p1| - rest (Mueller et al. 2007, PBD sec. 3.3).

The stretch springs of chains, cloth edges and soft links; compliance 0 is an inextensible link.
"""
import numpy as np
import taichi as ti

from .base import ScalarConstraint


@ti.func
def distance_constraint(p, q):
    d = p[0, :] - p[1, :]
    length = d.norm()
    n = d / length if length > 1e-12 else ti.Vector([0.0, 0.0, 0.0])
    return length - q[0], ti.Matrix.rows([n, -n])


class DistanceConstraints(ScalarConstraint):
    """Pairs (i, j) kept at rest length [m]; the stats report max and mean |C| / rest."""

    arity = 2
    param_count = 1
    residual_key = "max_stretch"
    mean_key = "mean_stretch"
    evaluate = staticmethod(distance_constraint)

    @staticmethod
    @ti.func
    def error(C, q):
        return ti.abs(C) / q[0] if q[0] > 0 else ti.abs(C)

    drawn = False       # Scene.add_distance_constraints(..., drawn=True): strings, drawn

    def segments(self, world):
        if not self.drawn:
            return None
        x = world.positions()
        return np.stack([x[self.indices[:, 0]], x[self.indices[:, 1]]], axis=1)
