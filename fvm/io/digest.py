"""sha256 of every dataset in HDF5 files: two runs gave the same numbers, or which datasets differ.

    python -m fvm.io.digest runs/a/results.h5 [more.h5 ...] [--json out.json]
    python -m fvm.io.digest --against old.json runs/a/results.h5 ...   # exit 1 on any difference
    python -m fvm.io.digest --root runs/a --json a.json runs/a/*/results.h5   # files named from runs/a

Hashes the array bytes (dtype and shape included) of each dataset, not the file: attributes carry
wall-clock times and the software's commit, which differ between two runs of the same physics.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import h5py
import numpy as np


def digest(path: str | Path) -> dict[str, str]:
    """{dataset name: sha256 hex} for every dataset in the HDF5 file ``path``."""
    out: dict[str, str] = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            a = np.ascontiguousarray(obj[()])
            h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
            out[name] = h.hexdigest()

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def differences(old: dict[str, dict[str, str]], new: dict[str, dict[str, str]]) -> list[str]:
    """Lines naming each file and dataset whose hash differs, or that one side lacks."""
    lines = []
    for path in sorted(set(old) | set(new)):
        a, b = old.get(path), new.get(path)
        if a is None or b is None:
            lines.append(f"{path}: only in {'new' if a is None else 'old'}")
            continue
        lines += [f"{path}:{k}: {'differs' if k in a and k in b else 'missing on one side'}"
                  for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fvm.io.digest", description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help="HDF5 files (results.h5, zones.h5, element-test .h5)")
    ap.add_argument("--json", help="write {file: {dataset: sha256}} here")
    ap.add_argument("--against", help="a JSON written by --json: report every difference, exit 1 on any")
    ap.add_argument("--root", help="name the files by their path from this folder (to compare two run trees)")
    args = ap.parse_args(argv)
    new = {str(Path(p).relative_to(args.root) if args.root else p): digest(p) for p in args.files}
    if args.json:
        Path(args.json).write_text(json.dumps(new, indent=1, sort_keys=True))
        print(f"{sum(len(s) for s in new.values())} datasets of {len(new)} files -> {args.json}")
    if not args.against:
        if not args.json:
            for path, sums in new.items():
                for name, h in sorted(sums.items()):
                    print(f"{h}  {path}:{name}")
        return 0
    diff = differences(json.loads(Path(args.against).read_text()), new)
    n = sum(len(s) for s in new.values())
    print("\n".join(diff) if diff else f"identical: {n} datasets in {len(new)} files")
    return 1 if diff else 0

if __name__ == "__main__":
    sys.exit(main())
