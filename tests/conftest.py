import atexit
import os
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

# Every test session starts from an empty packing cache (issue 22): a DEM test's outcome must not
# depend on which packings a user's cache holds, so each test prepares what it uses (shared within
# the session; subprocesses inherit the variable). GEOMS_TEST_CACHE=DIR reuses DIR instead, to
# iterate quickly on one machine; CI never sets it.
if os.environ.get("GEOMS_TEST_CACHE"):
    os.environ["GEOMS_CACHE"] = os.environ["GEOMS_TEST_CACHE"]
else:
    os.environ["GEOMS_CACHE"] = tempfile.mkdtemp(prefix="geoms-test-cache-")
    atexit.register(shutil.rmtree, os.environ["GEOMS_CACHE"], True)

from fvm.spec import data as _data  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DATA = _data.root()   # the repository's data/ (or $GEOMS_DATA)
