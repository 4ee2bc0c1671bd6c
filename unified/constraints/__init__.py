from .base import Constraint, ScalarConstraint
from .colliders import Colliders
from .contact import ParticleContacts
from .distance import DistanceConstraints

__all__ = ["Constraint", "ScalarConstraint", "Colliders", "ParticleContacts",
           "DistanceConstraints"]
