"""Materials: the written contract (``protocol``) and its checks (``conformance``: the engines'
base class too), linear elasticity, tensor measures, the engine registry and the config schema
helpers engines validate their tables with. The bottom layer of fvm: it imports nothing else
from fvm."""
from .conformance import MaterialBase
from .elastic import LinearElastic
from .measures import deviator, trace
from .protocol import (Diagnostics, Material, MaterialLost, Microstructure, NominalCost, Probe, Provenance, Snapshots,
                       Timing, check_dt, check_spin, check_step, check_strain_rate, check_stress, diagnostics_of,
                       provenance_of, timing_of)

__all__ = ["Material", "MaterialLost", "Diagnostics", "Microstructure", "Snapshots", "Probe", "Timing", "NominalCost",
           "Provenance", "diagnostics_of", "provenance_of", "timing_of", "check_stress", "check_strain_rate",
           "check_spin", "check_dt", "check_step", "MaterialBase", "LinearElastic", "trace", "deviator"]
