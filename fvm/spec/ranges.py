"""Plausible ranges of the site's physical inputs (SI; pga in g): outside them a config is rejected."""
from __future__ import annotations

from ..material.schema import plausible

PGA_MAX = 5.0                 # g: largest [motion] pga accepted
PGA_UNUSUAL = 1.5             # g: a [motion] pga above it is warned about (is it in m/s2?); few records exceed it
ZONE_SIZE = (1e-3, 1e3)       # m: zone sizes (column, box, layer, mesh file)
DENSITY = plausible(500.0, 5000.0, "kg/m3")   # soil, layer, rock and water density
BIOT = (1e5, 1e11)            # Pa: Biot modulus M (0 also allowed: no coupling)
PERMEABILITY = (1e-12, 1.0)   # m/s, hydraulic conductivity (clay to open gravel); 0 is also allowed
