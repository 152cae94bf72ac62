"""fvm.io.digest: equal arrays hash equal whatever the attributes; one changed value, dtype or
shape is reported by file and dataset name."""
import h5py
import numpy as np

from fvm.io import digest


def _write(path, a, attr="x"):
    with h5py.File(path, "w") as f:
        f.attrs["created"] = attr
        f.create_dataset("zones/p", data=a)
        f.create_dataset("time", data=np.arange(3.0))


def test_digest_tells_same_numbers_from_different(tmp_path):
    a = np.linspace(0, 1, 12).reshape(3, 4)
    _write(tmp_path / "a.h5", a, "monday")
    _write(tmp_path / "b.h5", a.copy(), "tuesday")          # other attributes: same numbers
    b = a.copy()
    b[2, 3] = np.nextafter(b[2, 3], 2.0)                    # one ulp
    _write(tmp_path / "c.h5", b)
    _write(tmp_path / "d.h5", a.astype(np.float32))
    _write(tmp_path / "e.h5", a.reshape(4, 3))
    h = {k: digest.digest(tmp_path / f"{k}.h5") for k in "abcde"}
    assert set(h["a"]) == {"zones/p", "time"}
    assert h["a"] == h["b"]
    for k in "cde":
        assert digest.differences({"f": h["a"]}, {"f": h[k]}) == ["f:zones/p: differs"]


def test_digest_cli_exit_code(tmp_path):
    _write(tmp_path / "a.h5", np.ones(4))
    ref = tmp_path / "ref.json"
    assert digest.main([str(tmp_path / "a.h5"), "--json", str(ref)]) == 0
    assert digest.main([str(tmp_path / "a.h5"), "--against", str(ref)]) == 0
    _write(tmp_path / "a.h5", np.zeros(4))
    assert digest.main([str(tmp_path / "a.h5"), "--against", str(ref)]) == 1


def test_digest_root_names_files_from_a_folder(tmp_path):
    for run in ("old", "new"):
        (tmp_path / run / "col").mkdir(parents=True)
        _write(tmp_path / run / "col" / "r.h5", np.ones(4))
    ref = tmp_path / "ref.json"
    old, new = tmp_path / "old", tmp_path / "new"
    assert digest.main([str(old / "col/r.h5"), "--root", str(old), "--json", str(ref)]) == 0
    assert digest.main([str(new / "col/r.h5"), "--root", str(new), "--against", str(ref)]) == 0
