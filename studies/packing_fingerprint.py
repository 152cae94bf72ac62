"""Prepare the reference packing of rev_yade.fingerprint afresh and print its fingerprint; with
--write, make it the reference (data/reference/packing_fingerprint.json) after a CACHE_VERSION bump.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.packing_fingerprint [--write]
"""
import json
import sys

from fvm.spec import data
from rev_yade.fingerprint import REFERENCE, prepare_case


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    got = prepare_case()
    print(json.dumps(got, indent=1))
    if "--write" in argv:
        path = data.root() / REFERENCE
        path.write_text(json.dumps(got, indent=1) + "\n")
        print("wrote", path)


if __name__ == "__main__":
    main()
