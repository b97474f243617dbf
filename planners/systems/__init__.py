"""Mechanical systems for the discretizations: the base description and the paper's two."""

from planners.systems.base import (
    ConstantMassSystem,
    ForceDerivatives,
    LagrangianDerivatives,
    MechanicalSystem,
)
from planners.systems.mass_spring import MassSpring
from planners.systems.slung_load import SlungLoadPointMass

__all__ = [
    "ConstantMassSystem",
    "ForceDerivatives",
    "LagrangianDerivatives",
    "MassSpring",
    "MechanicalSystem",
    "SlungLoadPointMass",
]
