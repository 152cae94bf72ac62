"""ParaView files of a run: an XDMF time series of the zones, a VTU of the last frame, and the index
(index.json, one PVD per zone) of an engine's snapshots."""
from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from .results import read


def write_paraview(results_path, out_dir, max_frames: int = 200):
    """XDMF time series (zones: p', q, pore pressure, r_u, Darcy flux (m/s, a vector, with flow),
    strain; nodes: displacement where recorded)
    and a VTU of the last frame, for ParaView."""
    import meshio

    data = read(results_path)
    out_dir = Path(out_dir)
    nodes = data["mesh/nodes"]
    cells = [(kind, data[f"mesh/{name}"]) for kind, name in (("hexahedron", "hexahedra"), ("tetra", "tetrahedra"))
             if data[f"mesh/{name}"].size]
    times = data["time"]
    frames = np.unique(np.linspace(0, len(times) - 1, min(max_frames, len(times))).astype(int)) if len(times) else []
    n_hex = len(data["mesh/hexahedra"])
    fields = ["mean_effective_stress", "deviatoric_stress", "pore_pressure", "excess_pore_pressure_ratio",
              "darcy_flux", "coordination_mechanical", "fabric_anisotropy", "fabric_weighted_anisotropy",
              "sliding_fraction", "normal_force_mean"]   # the last five with [output] microstructure

    def cell_data(i):
        cd = {name: np.asarray(data[f"zones/{name}"][i]) for name in fields if f"zones/{name}" in data}
        strain = data["zones/strain"][i]
        cd["shear_strain_xz"] = 2 * strain[:, 0, 2]
        cd["axial_strain_z"] = -strain[:, 2, 2]
        return {k: [v[:n_hex], v[n_hex:]][: len(cells)] if len(cells) == 2 else [v] for k, v in cd.items()}

    xdmf = out_dir / "zones.xdmf"
    with contextlib.chdir(out_dir):  # meshio writes the heavy-data .h5 into the working directory
        with meshio.xdmf.TimeSeriesWriter(xdmf.name) as writer:
            writer.write_points_cells(nodes, cells)
            for i in frames:
                writer.write_data(float(times[i]), cell_data=cell_data(i))
    if len(frames):
        meshio.write(out_dir / "final.vtu", meshio.Mesh(nodes, cells, cell_data=cell_data(frames[-1])))
    return xdmf


def write_snapshot_index(directory, entries: list[dict]) -> list[Path]:
    """Index of an engine's snapshots (``[output] snapshots``) under ``directory``: ``index.json``
    (the entries: zone, time (s), files relative to ``directory``) and one ParaView collection
    ``zone_<zzzz>.pvd`` per zone over its VTUs in time order (File > Open, then the time slider)."""
    import json
    from xml.sax.saxutils import quoteattr

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    entries = sorted({(e["zone"], e.get("vtu")): e for e in entries}.values(), key=lambda e: (e["zone"], e["time"]))
    (directory / "index.json").write_text(json.dumps(entries, indent=1))
    written = [directory / "index.json"]
    for zone in sorted({e["zone"] for e in entries}):
        rows = "".join(f'    <DataSet timestep="{e["time"]!r}" part="0" file={quoteattr(e["vtu"])}/>\n'
                       for e in entries if e["zone"] == zone and "vtu" in e)
        pvd = directory / f"zone_{zone:04d}.pvd"
        pvd.write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{rows}'
                       f'  </Collection>\n</VTKFile>\n')
        written.append(pvd)
    return written


def read_snapshot_index(directory) -> list[dict]:
    """The entries of ``index.json`` under ``directory`` ([] if there is none)."""
    import json
    path = Path(directory) / "index.json"
    return json.loads(path.read_text()) if path.is_file() else []
