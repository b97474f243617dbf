"""Mechanical systems for the discretizations: the base description and the paper's two."""

from planners.systems.base import (
    ConstantMassSystem,
    ForceDerivatives,
    LagrangianDerivatives,
    MechanicalSystem,
)
from planners.systems.mass_spring import MassSpring
from planners.systems.slung_load import FT, LB, SlungLoadPointMass

__all__ = [
    "FT",
    "LB",
    "ConstantMassSystem",
    "ForceDerivatives",
    "LagrangianDerivatives",
    "MassSpring",
    "MechanicalSystem",
    "SlungLoadPointMass",
]
