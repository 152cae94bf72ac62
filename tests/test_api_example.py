"""The README's Python API example runs as it is (issue 27 item 5): fvm.run with a dict and
overrides, fvm.read, fvm.to_dataframe."""
import re

import pytest

from conftest import REPO


def readme_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1
    return blocks[0]


def test_the_readme_api_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(readme_example(), "README.md (Python API)", "exec"), namespace)
    study = namespace["study"]
    assert sorted(study.pga.unique()) == [0.2, 0.4] and set(study.layer) == {"loose", "dense"}
    assert len(study) == 2 * 10 and (tmp_path / "runs/study/pga_0.4/results.h5").is_file()
    assert not (tmp_path / "runs/study/pga_0.4/figures").exists()   # figures=False
    printed = capsys.readouterr().out
    assert "loose" in printed and "dense" in printed


def test_read_and_to_dataframe_give_units_and_the_zone_order(tmp_path):
    import fvm
    site = {"run": {"engine": "elastic", "duration": 0.01}, "mesh": {"zones": 4},
            "material": {"shear_modulus": 5e7}, "water": {}}
    out = fvm.run(site, tmp_path / "r", figures=False)
    d = fvm.read(out)
    assert d is not None and fvm.read(out / "results.h5")["time"].shape == d["time"].shape
    df = fvm.to_dataframe(d)
    first = df[df.time == 0]
    assert list(first.zone) == [0, 1, 2, 3] and list(first.depth) == pytest.approx([3.5, 2.5, 1.5, 0.5])
    assert df.attrs["units"]["mean_effective_stress"] == "Pa" and df.attrs["units"]["depth"] == "m"
    assert (first.sigma_v > 0).all()   # compression-positive
    import h5py
    with h5py.File(out / "results.h5") as f:
        missing = []
        f.visititems(lambda name, obj: missing.append(name) if isinstance(obj, h5py.Dataset)
                     and obj.attrs.get("units") in (None, "unknown") else None)
        assert not missing, missing
        assert f["zones/strain"].attrs["sign"].startswith("extension-positive")
