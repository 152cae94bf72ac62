"""Run a column from inside a YADE session: ``yade -n -x scripts/yade_column.py run CONFIG --out DIR
[--set table.key=value ...]`` (any ``python -m fvm`` command line). YADE's own Python runs the host,
and with ``[material] backend = "inline"`` the REVs in this very process (``O`` holds them, one scene
each); local workers are started as usual (``launcher = "yade"`` to start them with this YADE too).

fvm and rev_yade are found from this file's repository; the geomultiscale entry points (the engine
registry) from the repository's .venv when there is one (``make setup``), else from PYTHONPATH.
"""
import site
import sys
from pathlib import Path

REPO = Path(sys.argv[0]).resolve().parents[1]   # under yade, __file__ is yade's own; argv[0] is this script
for venv_site in sorted((REPO / ".venv" / "lib").glob("python3*/site-packages")):
    site.addsitedir(str(venv_site))   # the editable install: its entry points (and .pth)
sys.path.insert(0, str(REPO))

if __name__ == "__main__":
    from fvm.app.cli import main

    sys.exit(main(sys.argv[1:]))
