"""``[output]`` extras of a run: the engine's microstructure in results.h5 and its snapshots.

Snapshots are taken at the end of the first macro step at or after each requested time (within half a
step: t = 0.0 is the state when shaking starts), and "end" after the last step, by the engine's
optional ``Snapshots`` capability; the files go to ``OUT/snapshots`` with an index (``index.json``,
one PVD per zone: ``fvm.io.paraview.write_snapshot_index``). A rewind or a resume takes again those
after the time it returns to (same file names: the files are replaced).
"""
from __future__ import annotations

from pathlib import Path

from ..io.paraview import read_snapshot_index, write_snapshot_index
from ..material.protocol import Microstructure, Snapshots
from ..material.schema import ConfigError

DIRECTORY = "snapshots"


def check_capabilities(material, output, engine: str) -> None:
    """ConfigError naming the [output] key the engine cannot serve."""
    if output.microstructure and not isinstance(material, Microstructure):
        raise ConfigError(f"[output] microstructure = true: engine {engine!r} has no microstructure (rev_yade has)")
    if output.snapshots and not isinstance(material, Snapshots):
        raise ConfigError(f"[output] snapshots = {list(output.snapshots)!r}: engine {engine!r} takes no snapshots "
                          f"(rev_yade does)")


class SnapshotTaker:
    """Calls ``material.snapshot`` at the configured times; ``self(model)`` after every step."""

    def __init__(self, out_dir, output, material):
        self.directory = Path(out_dir) / DIRECTORY
        self.times = [t for t in output.snapshots if t != "end"]
        self.at_end = "end" in output.snapshots
        self.zones = output.snapshot_zones
        self.material = material
        self.index = read_snapshot_index(self.directory)
        self.taken = {e["requested"] for e in self.index}

    def back_to(self, time: float) -> None:
        """After a rewind (or a resume) to ``time`` (s): what was taken after it is taken again."""
        self.index = [e for e in self.index if e["time"] <= time]
        self.taken = {e["requested"] for e in self.index}

    def __call__(self, model) -> None:
        for t in self.times:
            if t not in self.taken and model.time >= t - 0.5 * model.dt:
                self.take(model.time, t)

    def finish(self, model) -> None:
        if self.at_end:
            self.take(model.time, "end")

    def take(self, time: float, requested) -> None:
        entries = self.material.snapshot(self.zones, self.directory, time)
        done = {e["zone"] for e in entries}
        self.index = [e for e in self.index if not (e["requested"] == requested and e["zone"] in done)]
        self.index += [dict(e, requested=requested) for e in entries]
        self.taken.add(requested)
        write_snapshot_index(self.directory, self.index)
