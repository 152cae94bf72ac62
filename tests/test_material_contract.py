"""The Material contract (fvm/material/protocol.py), rule by rule, on every registered engine's
conformance cases (fvm.material.conformance): elastic, p2psand, dm04, and rev_yade with a tiny
REV (300 spheres, cached packing) inline, on a local worker and as its cost model."""
import numpy as np
import pytest

from fvm.material import Material, conformance
from fvm.material.registry import available_engines, conformance_cases_of

NZ = 2
CASES = [c for e in available_engines().values() for c in conformance_cases_of(e)]


def params(cases):
    """(case, check) pairs; rule 10 only for cases that can lose their material (``fail``, ``lost``)."""
    return [pytest.param(c, name, id=f"{c.name}-{name}", marks=[getattr(pytest.mark, m) for m in c.marks])
            for c, name in conformance.pairs(cases) if name != "rule10" or (c.fail is not None and c.lost)]


@pytest.mark.parametrize("case, check", params(CASES))
def test_contract(case, check):
    checked = conformance.check_case(case, [check])[check]
    assert checked or check == "rule9"   # rule 9 without case.fail: its dt part only (no failure to provoke)


def test_every_registered_engine_supplies_a_conformance_case():
    engines = available_engines()
    assert {"elastic", "p2psand", "dm04", "rev_yade"} <= set(engines)
    assert all(conformance_cases_of(e) for e in engines.values()), [n for n, e in engines.items()
                                                                    if not conformance_cases_of(e)]


def test_every_registered_engine_builds_a_material_with_its_zone_data():
    tables = {"elastic": {"shear_modulus": 30e6}, "p2psand": {"relative_density": 0.6}, "dm04": {"void_ratio": 0.8},
              "rev_yade": {"relative_density": 0.6, "workers": 1}}
    engines = available_engines()
    assert set(tables) <= set(engines)
    for name, table in tables.items():
        engines[name].validate(table)
        material = engines[name].build(table, NZ)
        try:
            assert isinstance(material, Material)
            data = engines[name].zone_data(table, NZ)
            assert all(np.shape(v) == (NZ,) for v in data.values()), name
        finally:
            material.close()
