"""Checkpoints are data (issue 22 item 7): an npz archive read without pickles and a JSON header,
checked before anything is restored. A crafted pickle where a run's checkpoint belongs (its name
or the older ``checkpoint.pkl``) is refused and runs nothing; so is an archive holding a pickled
array, and one whose format, keys, dtypes or shapes are not the model's."""
import io
import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA, REPO
from fvm.app import checkpoint, run

CONFIG = f"""
[run]
engine = "elastic"
duration = 0.1
output_interval = 0.002
checkpoint_every = 0.02
[mesh]
zones = 4
[material]
shear_modulus = 30e6
poisson = 0.3
[water]
table = 4.0
biot_modulus = 2e8
[motion]
file = "{DATA / 'ground_motions' / 'RSN765_LOMAP_G01090.AT2'}"
pga = 0.8
strongest = 0.5
"""


class Payload:
    """Unpickled, creates ``marker``: what a crafted checkpoint.pkl would do (any code at all)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    (d / "c.toml").write_text(CONFIG)
    return run.run(d / "c.toml", d / "out")


def run_dir(finished, tmp_path):
    """A copy of the finished run (config.toml, results.h5, checkpoint.npz) to tamper with."""
    out = tmp_path / "out"
    out.mkdir()
    for name in ("config.toml", "results.h5", checkpoint.NAME):
        (out / name).write_bytes((finished / name).read_bytes())
    return out


def test_the_payload_runs_when_unpickled(tmp_path):
    """The crafted files below would run code if anything unpickled them."""
    pickle.loads(pickle.dumps(Payload(tmp_path / "ran")))
    assert (tmp_path / "ran").exists()


@pytest.mark.parametrize("name, message", [
    (checkpoint.NAME, r"not a checkpoint of this version .*not an npz \(zip\) archive.*not loaded"),
    (checkpoint.LEGACY, r"checkpoint\.pkl is a checkpoint of an older version, a Python pickle: an unsafe format"),
])
def test_a_crafted_pickle_where_the_checkpoint_belongs_is_refused_and_runs_nothing(finished, tmp_path, name, message):
    out = run_dir(finished, tmp_path)
    marker = tmp_path / "ran"
    (out / checkpoint.NAME).unlink()
    (out / name).write_bytes(pickle.dumps({"format": 2, "model": Payload(marker)}))
    with pytest.raises(ValueError, match=message):
        run.run(None, out, resume=True)
    proc = subprocess.run([sys.executable, "-m", "fvm", "resume", str(out)], cwd=REPO, capture_output=True,
                          text=True, env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=300)
    assert proc.returncode == 2 and "error: resume:" in proc.stderr and str(out / name) in proc.stderr, proc.stderr
    assert not marker.exists()


def rewrite(path, change):
    """Rewrite the checkpoint at ``path`` after ``change(header, arrays)`` (header kept consistent by it)."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    head = json.loads(arrays.pop("header").tobytes())
    change(head, arrays)
    buf = io.BytesIO()
    np.savez(buf, header=np.frombuffer(json.dumps(head).encode(), np.uint8), **arrays)
    path.write_bytes(buf.getvalue())


def reshape(key, shape=None, dtype=None):
    def change(head, arrays):
        a = arrays[key]
        a = np.zeros(shape or a.shape, dtype or a.dtype)
        arrays[key] = a
        head["arrays"][key] = [a.dtype.str, list(a.shape), True]
    return change


def drop(key):
    def change(head, arrays):
        del arrays[key], head["arrays"][key]
    return change


def pickled_array(marker):
    def change(head, arrays):   # np.savez pickles an object array; np.load(allow_pickle=False) refuses it
        arrays["model/x"] = np.array([Payload(marker)], dtype=object)
        head["arrays"]["model/x"] = ["|O", [1], True]
    return change


def version(head, arrays):
    head["format"] = 2


@pytest.mark.parametrize("change, message", [
    (version, r"not a checkpoint of this version .*: format 2; not loaded"),
    (reshape("model/x", shape=(3, 3)), r"model/x: float64 \(3, 3\), the model's is float64 \(20, 3\)"),
    (reshape("model/fixed", dtype=np.float64), r"model/fixed: float64 .*, the model's is bool"),
    (reshape("model/material/stress", shape=(2, 3, 3)), r"the material's state: .*shape \(2, 3, 3\)"),
    (drop("model/v"), r"the model's part has keys \['model/v'\]"),
    (drop("model/material/stress"), r"the material's state: 'stress'"),
    (lambda head, arrays: head["arrays"].pop("model/u"), r"arrays \['model/u'\] in the archive or in its header only"),
    (lambda head, arrays: head["arrays"]["model/time"].__setitem__(1, [2]), r"model/time: <f8 \[\], its header says"),
    ("pickled", r"unreadable \(Object arrays cannot be loaded when allow_pickle=False\)"),
])
def test_a_checkpoint_not_of_the_models_format_and_shapes_is_refused(finished, tmp_path, change, message):
    out = run_dir(finished, tmp_path)
    marker = tmp_path / "ran"
    rewrite(out / checkpoint.NAME, pickled_array(marker) if change == "pickled" else change)
    with pytest.raises(ValueError, match=message) as error:
        run.run(None, out, resume=True)
    assert str(out / checkpoint.NAME) in str(error.value) and not marker.exists()


def test_a_checkpoint_holds_the_models_state_bit_for_bit(finished, tmp_path):
    """What is restored is what was saved: every array (dtype, shape, bytes) and scalar (type, value)."""
    from fvm.spec import config
    from fvm.site.column import build_model
    c = config.load(finished / "config.toml")
    model, other = build_model(c), build_model(c)
    checkpoint.load(finished / checkpoint.NAME, model)   # the end of the run: a shaken state
    saved = model.state()
    schedule = checkpoint.Schedule(2, 0.02, 0.03)
    checkpoint.save(tmp_path / checkpoint.NAME, model, 7, schedule, reload=False)
    assert checkpoint.load(tmp_path / checkpoint.NAME, other) == dict(rows=7, schedule=schedule, exact=False)
    restored = other.state()
    assert np.abs(saved["v"]).max() > 0
    for a, b in ((saved, restored), (saved.pop("material"), restored.pop("material"))):
        assert a.keys() == b.keys()
        for key, value in a.items():
            assert type(b[key]) is type(value), key
            if isinstance(value, np.ndarray):
                assert b[key].dtype == value.dtype and np.array_equal(b[key], value), key
            else:
                assert b[key] == value, key


def test_p2psand_refuses_a_state_not_one_per_zone():
    """The P2PSand kernel reads its state arrays unchecked: restore checks every shape (rule 7)."""
    from p2psand import P2PSand
    m = P2PSand()
    m.initialize(np.diag([-50e3, -50e3, -100e3])[None].repeat(3, 0), relative_density=0.6)
    state = m.state()
    m.restore(state)
    with pytest.raises(ValueError, match=r"restore: state \['alpha'\] not of the shape of 3 zones"):
        m.restore({**state, "alpha": state["alpha"][:, :2]})
