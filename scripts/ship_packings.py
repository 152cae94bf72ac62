"""Ship prepared packings with the code (data/packings/, read by rev_yade.dem.packing.find after the cache).

A new user's `make run` and `make test` then load the default column's and the test suite's
packings instead of preparing them (minutes each). Made from a cache the suite and the main job
filled from empty, so every shipped packing was prepared by the code of this commit:

    d=$(mktemp -d); GEOMS_TEST_CACHE=$d make test; GEOMS_CACHE=$d make run
    OMP_NUM_THREADS=1 .venv/bin/python scripts/ship_packings.py --from $d [--keep-old]

Writes data/packings/<key>.scene.gz (YADE scene bytes, gzip) and <key>.json (the cache's
config and meta), and data/packings/INDEX.md (one row per packing: its identity and provenance).
Packings of another CACHE_VERSION are never loaded (their keys are not asked for);
tests/test_packing_library.py fails while the library holds any, or a packing whose key its own
config does not give.
"""
from __future__ import annotations

import argparse
import gzip
import json
import pathlib
import sys

import numpy as np

from rev_yade.config import RevConfig

HEADER = """# Packings shipped with the code

Read by `rev_yade.dem.packing.find` after the cache (and copied into it). Each was prepared from an
empty cache by the commit named (`+dirty`: with uncommitted changes that did not touch the
preparation; the reference packing of `tests/test_packing_fingerprint.py` pins it), with the command
of `scripts/ship_packings.py`;
`tests/test_packing_library.py` checks that each key is the one its config gives under this
version's `CACHE_VERSION`. Stress in kPa, compression-positive (x, y, z).

"""
HEADER += ("| key | N, model x scale, boundary, recipe, seed | goal stress (kPa) | e0 -> e | coordination geometric / "
           "mechanical | mu_c | prepared by (commit), seconds |\n|---|---|---|---|---|---|---|\n")


def key_of(meta: dict) -> str:
    cfg = RevConfig(**{k: v for k, v in meta["config"].items() if k != "cache_dir"})
    m = meta["meta"]
    return cfg.packing_key(np.array(m["goal"]), m["e0"], m["seed"])


def row(key: str, meta: dict) -> str:
    c, m = meta["config"], meta["meta"]
    ident = m.get("identity", {})
    goal = -np.diag(np.array(m["goal"])) / 1e3
    z = ident.get("coordination"), ident.get("mechanical_coordination")
    zs = "-" if z[0] is None else f"{z[0]:.2f} / {z[1]:.2f}"
    return (f"| {key} | {c['n_particles']}, {c['model']} x {c['scale']:g}, {c['boundary']}, {c['compaction']}, "
            f"{m['seed']} | {goal[0]:.3f}, {goal[1]:.3f}, {goal[2]:.3f} | {m['e0']:.4f} -> {m['e']:.4f} | {zs} | "
            f"{m['mu_c']:.4f} | {m.get('prepared_by', 'unknown')}, {m.get('prep_seconds', 0):.0f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--from", dest="source", required=True, help="a cache filled from empty")
    ap.add_argument("--keep-old", action="store_true", help="keep shipped packings the cache does not hold")
    a = ap.parse_args(argv)
    lib = RevConfig.library_path()
    lib.mkdir(parents=True, exist_ok=True)
    if not a.keep_old:
        for f in list(lib.glob("*.scene.gz")) + list(lib.glob("*.json")):
            f.unlink()
    for scene in sorted(pathlib.Path(a.source).glob("*.scene")):
        key = scene.stem
        meta_text = scene.with_suffix(".json").read_text()
        meta = json.loads(meta_text)
        if key_of(meta) != key:
            sys.exit(f"{scene}: its config gives key {key_of(meta)}, not {key} (another CACHE_VERSION?)")
        meta["meta"]["identity"] = _identity(scene, meta)
        (lib / f"{key}.scene.gz").write_bytes(gzip.compress(scene.read_bytes(), mtime=0))
        (lib / f"{key}.json").write_text(json.dumps(meta, indent=1))
    rows = [row(f.name[:-len(".json")], json.loads(f.read_text())) for f in sorted(lib.glob("*.json"))]
    (lib / "INDEX.md").write_text(HEADER + "\n".join(rows) + "\n")
    print(f"{len(rows)} packings in {lib}")


def _identity(scene: pathlib.Path, meta: dict) -> dict:
    """The packing's identity (rev_yade.dem.packing.identity), YADE loading it here."""
    from rev_yade.dem.packing import identity
    from rev_yade.dem.scene import Rev
    cfg = RevConfig(**{k: v for k, v in meta["config"].items() if k != "cache_dir"})
    return identity(Rev.from_bytes(cfg, scene.read_bytes()), scene.stem)


if __name__ == "__main__":
    main()
