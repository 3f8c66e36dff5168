"""Exact imperial-to-SI conversion factors.

Every factor is derived from the two exact definitions below (international foot and
pound-force), never typed as a rounded number, so the paper's data convert exactly.
"""

from __future__ import annotations

#: International foot, m (exact by definition, 1959).
FT = 0.3048
#: Standard gravity, m/s^2 (exact by definition).
G0 = 9.80665
#: Avoirdupois pound mass, kg (exact by definition).
LB = 0.45359237
#: Pound-force, N: one pound mass under standard gravity (= 4.4482216152605 N).
LBF = LB * G0
#: Slug, kg: 1 lbf s^2 / ft (= 14.593902937... kg).
SLUG = LBF / FT
#: Slug foot squared, kg m^2.
SLUG_FT2 = SLUG * FT**2
#: Pound-force foot squared (bending stiffness EI), N m^2.
LBF_FT2 = LBF * FT**2
#: Pound-force per square foot (pressure), Pa.
PSF = LBF / FT**2
#: Slug per cubic foot (density), kg/m^3.
SLUG_FT3 = SLUG / FT**3
#: Square foot, m^2.
FT2 = FT**2
#: Standard gravity in ft/s^2 (32.17405 ft/s^2); the paper quotes 32.174.
G0_FPS2 = G0 / FT
