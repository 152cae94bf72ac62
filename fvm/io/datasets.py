"""What every results.h5 dataset holds: its unit, its sign convention and a description. The writer
(fvm.io.results) puts them on each dataset as the attributes ``units``, ``sign`` and
``description``; ``docs/results.md`` is generated from this table (``python -m fvm.io.datasets``,
tests/test_results_doc.py fails when it is stale).

Zones are numbered from the base up (zone 0 is the bottom one of a column: its centroid is the
lowest, ``/mesh/zone_centroids``); the recorded nodes (``/nodes/ids``) are one vertical line, bottom
to top. Arrays hold stress tension-positive; the derived scalars p', q, r_u are compression-positive
as the reports are (fvm.material.measures).
"""
from __future__ import annotations

TENSION = "tension-positive (compression negative), as the arrays inside the code"
EXTENSION = "extension-positive: eps_zz < 0 is shortening (report axial strain as -eps_zz)"

# name: (units, sign, description); shapes: n rows (/time), nn nodes, k recorded nodes, nz zones
DATASETS = {
    "time": ("s", "", "[n] the time of every quantity of the row (a step's stress; velocities and displacements "
                      "interpolated to it); t = 0 is the start of the applied motion (add the file attribute "
                      "record_time_offset for the record's own time)"),
    "mesh/nodes": ("m", "z up", "[nn, 3] node coordinates"),
    "mesh/hexahedra": ("-", "", "[nh, 8] node indices of the hexahedral zones (VTK order)"),
    "mesh/tetrahedra": ("-", "", "[nt, 4] node indices of the tetrahedral zones"),
    "mesh/zone_centroids": ("m", "z up", "[nz, 3] zone centres; zone 0 is the bottom zone of a column"),
    "mesh/zone_volumes": ("m3", "", "[nz] zone volumes"),
    "nodes/ids": ("-", "", "[k] recorded nodes (indices into /mesh/nodes): one vertical line, bottom to top"),
    "nodes/acceleration": ("m/s2", "along +x, +y, +z", "[n, k, 3] acceleration of the recorded nodes"),
    "nodes/velocity": ("m/s", "along +x, +y, +z", "[n, k, 3] velocity of the recorded nodes"),
    "nodes/displacement": ("m", "along +x, +y, +z", "[n, k, 3] displacement from the start (equilibrium included)"),
    "zones/effective_stress": ("Pa", TENSION, "[n, nz, 3, 3] effective stress tensor"),
    "zones/strain": ("-", EXTENSION, "[n, nz, 3, 3] strain: the time integral of the strain rate (symmetric "
                                     "velocity gradient) from the start, small-strain"),
    "zones/pore_pressure": ("Pa", "compression-positive (water pressure)", "[n, nz] pore pressure (total, "
                                                                            "hydrostatic part included)"),
    "zones/mean_effective_stress": ("Pa", "compression-positive", "[n, nz] p' = -tr(s')/3"),
    "zones/deviatoric_stress": ("Pa", ">= 0", "[n, nz] q = sqrt(3/2 s:s), s = dev(s')"),
    "zones/excess_pore_pressure_ratio": ("-", "positive: pore pressure above the first row's",
                                         "[n, nz] r_u = (p - p_ref) / sigma'_v,ref (with water; NaN where "
                                         "sigma'_v,ref <= 0). Under a vertical (P-wave) motion the total vertical "
                                         "stress oscillates with the wave, so r_u swings above 1 and below 0 "
                                         "without liquefaction: read it with p'"),
    "zones/darcy_flux": ("m/s", "along +x, +y, +z (up positive)", "[n, nz, 3] zone Darcy velocity (drainage = "
                                                                  "\"flow\" only)"),
    "reference/pore_pressure": ("Pa", "compression-positive", "[nz] p_ref of r_u: the first row's pore pressure"),
    "reference/vertical_effective_stress": ("Pa", "compression-positive", "[nz] sigma'_v,ref of r_u: the first "
                                                                          "row's"),
    "input/time": ("s", "", "[m] time of the applied motion's samples (0 = its start)"),
    "input/acceleration": ("m/s2", "along +direction", "[m] the motion as applied (window, ramps, baseline, "
                                                       "scaling) along [motion] direction"),
    # the engines' diagnostics (fvm.material.protocol.Diagnostics): the DEM REVs' (rev_yade.pool.RECORDED)
    "zones/inertial_number": ("-", ">= 0", "[n, nz] DEM REV: I = |D|_max d50 / sqrt(p' / rho_s) of the last macro "
                                           "step (|D|_max the largest principal strain rate); quasi-static below "
                                           "1e-3; meaningless where p' is near 0 (the figures mask it there)"),
    "zones/porosity": ("-", "", "[n, nz] DEM REV: 1 - solid volume / cell volume"),
    "zones/coordination": ("-", "", "[n, nz] DEM REV: mechanical coordination number 2 N_contacts / N_spheres "
                                    "(sphere-sphere contacts)"),
    "zones/kinetic_energy": ("J", ">= 0", "[n, nz] DEM REV: kinetic energy of its spheres (YADE "
                                          "utils.kineticEnergy: translation and rotation)"),
    "zones/n_sub": ("-", "", "[n, nz] DEM REV: DEM steps in the last macro step"),
}
UNKNOWN = ("unknown", "", "an engine's diagnostic not described in fvm.io.datasets")


def describe(name: str) -> dict:
    """The attributes of dataset ``name`` (an HDF5 path without the leading /)."""
    units, sign, description = DATASETS.get(name, UNKNOWN)
    return {"units": units, "sign": sign, "description": description}


def markdown() -> str:
    """docs/results.md."""
    lines = ["# results.h5: every dataset, its unit and sign", "",
             "Generated from `fvm/io/datasets.py` by `python -m fvm.io.datasets > docs/results.md`; "
             "`tests/test_results_doc.py` fails when it is stale. Each dataset carries the same as the "
             "attributes `units`, `sign` and `description`. Read a run with `fvm.read(DIR)` (a dict of arrays "
             "keyed by these paths, plus `attrs`), and per-zone histories as a table with "
             "`fvm.to_dataframe(fvm.read(DIR))` (README, *Python API*).", "",
             __doc__.split("\n\n", 1)[1].strip(), "",
             "File attributes: `format`, `created`, `software` (JSON: versions, engine), `config` (the TOML text as "
             "run), `config_dir`, `motion` (the record, window, ramps and PGA in words), `record_time_offset` (s: "
             "the record's time at t = 0), `layers` (JSON: name, top and bottom depth, zones of each "
             "[[layer]], top down; layered columns only), `checkpoint_every`, `record_every_steps`, `rewinds`.", "",
             "| dataset | units | sign | what |", "|---|---|---|---|"]
    lines += [f"| `/{name}` | {u} | {s} | {d} |" for name, (u, s, d) in DATASETS.items()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
