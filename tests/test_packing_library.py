"""The packings shipped in data/packings (scripts/ship_packings.py): every one is a live packing of
this code's CACHE_VERSION under its own key, listed in the index with its provenance, and a load
from an empty cache finds it there and copies it into the cache."""
import json

import numpy as np
import pytest

from rev_yade.config import RevConfig

LIBRARY = RevConfig.library_path()
SHIPPED = sorted(LIBRARY.glob("*.json"))


def _config(meta):
    return RevConfig(**{k: v for k, v in meta["config"].items() if k != "cache_dir"})


def test_every_shipped_packing_is_the_one_its_key_names_under_this_cache_version():
    assert SHIPPED, f"no packings in {LIBRARY}"
    index = (LIBRARY / "INDEX.md").read_text()
    for path in SHIPPED:
        key = path.name[:-len(".json")]
        meta = json.loads(path.read_text())
        m = meta["meta"]
        assert _config(meta).packing_key(np.array(m["goal"]), m["e0"], m["seed"]) == key, (
            f"{path}: not a packing of this CACHE_VERSION: re-make the library (scripts/ship_packings.py)")
        assert (LIBRARY / f"{key}.scene.gz").is_file() and f"| {key} |" in index
        assert m["prepared_by"] != "unknown" and abs(m["e"] - m["e0"]) <= meta["config"]["e_tol"] + 0.002


@pytest.mark.yade
def test_a_load_from_an_empty_cache_takes_the_shipped_packing_and_caches_it(tmp_path):
    from rev_yade.dem.packing import load_or_prepare
    meta = json.loads(SHIPPED[0].read_text())
    cfg = RevConfig(**{**meta["config"], "cache_dir": str(tmp_path)})
    m = meta["meta"]
    rev, loaded = load_or_prepare(cfg, np.array(m["goal"]), m["e0"], m["seed"])
    key = SHIPPED[0].name[:-len(".json")]
    assert loaded and (tmp_path / f"{key}.scene").is_file()
    assert rev.meta["identity"]["e"] == m["e"] and rev.meta["identity"]["key"] == key
