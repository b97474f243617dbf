"""Unit conversions: the paper states its figures in feet and pounds; the code works in SI."""

FT = 0.3048  # [m] per international foot
LB = 0.45359237  # [kg] per avoirdupois pound (mass)
LBF = 4.4482216152605  # [N] per pound-force
