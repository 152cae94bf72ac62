"""A cache key names one packing (issue 22): the reference packing of rev_yade.fingerprint,
prepared afresh, is the one recorded for this CACHE_VERSION (trials, e, stress and every sphere's
centre and radius, bit for bit)."""
import json

import pytest

from conftest import DATA
from rev_yade.config import CACHE_VERSION
from rev_yade.fingerprint import REFERENCE, prepare_case

pytestmark = pytest.mark.yade


def test_the_preparation_makes_the_recorded_packing_of_its_cache_version():
    ref = json.loads((DATA / REFERENCE).read_text())
    got = prepare_case()
    how = ("bump CACHE_VERSION in rev_yade/config.py and rewrite the reference with "
           "`python -m studies.packing_fingerprint --write`")
    assert got["case"] == ref["case"], "the reference case changed: " + how
    assert got["cache_version"] == ref["cache_version"], (
        f"CACHE_VERSION is {CACHE_VERSION}, the reference is of version {ref['cache_version']}: rewrite it with "
        "`python -m studies.packing_fingerprint --write`")
    assert got["fingerprint"] == ref["fingerprint"], (
        "the preparation made another packing under the same cache key: if the preparation changed, " + how +
        "; if the code did not change, this machine prepares differently from the ones measured (see "
        "rev_yade/fingerprint.py): please report it")
