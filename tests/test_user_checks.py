"""Checks that say what they read (issue 27 item 3): check and run echo the resolved record, warn
where a text record's units default to g or a pga looks like m/s2, refuse horizontal shaking with a
lateral condition that cannot carry shear (with the reason), name a missing dependent key's unit and
why it is needed; fvm plot redraws a compare directory."""
import numpy as np
import pytest

from conftest import DATA, REPO
from fvm.app import cli
from fvm.spec import config
from fvm.site.motion import G_STANDARD, read_motion

GILROY = DATA / "ground_motions" / "RSN765_LOMAP_G01090.AT2"
COLUMN = """
[run]
engine = "elastic"
duration = {duration}
output_interval = 0.005
[mesh]
zones = 4
[material]
shear_modulus = 50e6
[motion]
file = "{file}"
{motion}
[boundary]
lateral = "{lateral}"
"""


def write(tmp_path, motion="", lateral="tied", file=None, duration=0.05, name="c.toml"):
    path = tmp_path / name
    path.write_text(COLUMN.format(file=file or GILROY, motion=motion, lateral=lateral, duration=duration))
    return path


@pytest.fixture
def ms2_record(tmp_path):
    """A user's two-column text record in m/s2 (Gilroy Array #1, 3-5 s): peak 4.75 m/s2."""
    m = read_motion(GILROY)
    a = m.acc[600:1001]
    path = tmp_path / "mine.txt"
    np.savetxt(path, np.c_[np.arange(a.size) * m.dt, a], fmt="%.5f %.6f")
    return path


def check(capsys, path):
    assert cli.main(["check", str(path)]) == 0
    return capsys.readouterr().out


def test_check_echoes_the_record_it_resolved(tmp_path, capsys):
    out = check(capsys, write(tmp_path, 'pga = 0.5\nstrongest = 0.5\ndirection = "x"'))
    assert f"record: {GILROY}" in out and "format PEER AT2, units g (from the file's header)" in out
    assert "raw PGA 0.4846 g = 4.753 m/s2 at t = 4.225 s" in out
    assert "the strongest 0.5 s (kept whole), record time 3.655-4.555 s" in out
    assert "scaled x1.088 to PGA 0.5 g = 4.903 m/s2" in out
    assert "horizontal along x: S-wave" in out and "rigid base: the record is the base's own (within) motion" in out
    assert "host: 4 zones, dt " in out and "macro steps to t = 0.05 s" in out and "warning" not in out


def test_a_text_record_in_ms2_with_no_units_warns(tmp_path, capsys, ms2_record):
    out = check(capsys, write(tmp_path, file=ms2_record))
    assert "units g (by default: a text record is read as g unless [motion] units says otherwise)" in out
    assert "warning: [motion] mine.txt: a two-column text record with no [motion] units is read as g " \
           "(raw peak 4.753 g) - is it in m/s2 or cm/s2?" in out
    told = check(capsys, write(tmp_path, 'units = "m/s2"', file=ms2_record, name="told.toml"))
    assert "warning" not in told and "raw PGA 0.4846 g = 4.753 m/s2" in told


def test_a_run_starts_by_echoing_the_record_and_its_warnings(tmp_path, capsys, ms2_record):
    from fvm.app import run
    run.run(write(tmp_path, file=ms2_record, duration=0.02), tmp_path / "out")
    err = capsys.readouterr().err
    assert "record: " in err and "format two-column text, units g (by default" in err
    assert "warning: [motion] mine.txt: a two-column text record with no [motion] units is read as g" in err


def test_a_pga_that_looks_like_ms2_warns(tmp_path, capsys):
    out = check(capsys, write(tmp_path, "pga = 3.0"))
    assert "warning: [motion] pga = 3 g (29.4 m/s2): pga is in g, and few records exceed 1.5 g; for 3 m/s2 " \
           "write pga = 0.3059" in out
    assert "warning" not in check(capsys, write(tmp_path, "pga = 0.8", name="ok.toml"))


def test_horizontal_shaking_with_lateral_pressure_is_refused_with_the_reason(tmp_path):
    with pytest.raises(config.ConfigError, match=r'\[motion\] direction = "x" \(horizontal shaking, an S-wave\) with '
                                                 r'\[boundary\] lateral = "pressure": the lateral faces carry a normal '
                                                 r'stress only, no shear.*Use lateral = "tied"'):
        config.load(write(tmp_path, 'direction = "x"', lateral="pressure"))
    with pytest.raises(config.ConfigError, match=r'lateral = "fixed": .* nothing above the base can move with it'):
        config.load(write(tmp_path, 'direction = "y"', lateral="fixed"))
    assert config.load(write(tmp_path, 'direction = "z"', lateral="pressure")).warnings == ()   # a P-wave: fine
    box = write(tmp_path, 'direction = "x"', lateral="pressure").read_text().replace(
        "zones = 4", 'kind = "box"\ncounts = [4, 1, 2]\nsize = [4.0, 1.0, 2.0]')
    (tmp_path / "box.toml").write_text(box)
    warned = config.load(tmp_path / "box.toml").warnings
    assert len(warned) == 1 and "a box: its interior may be far enough from the faces" in warned[0]


def test_a_missing_dependent_key_names_its_unit_and_why(tmp_path):
    path = write(tmp_path, 'direction = "x"')
    path.write_text(path.read_text().replace('[boundary]', '[boundary]\nbase = "compliant"'))
    with pytest.raises(config.ConfigError, match=r'\[boundary\] rock_density is missing \(kg/m3; needed with base = '
                                                 r'"compliant" \(required there: the rock under the column\)\)'):
        config.load(path)
    path.write_text(path.read_text().replace('base = "rigid"', '').replace('lateral = "tied"', 'lateral = "tied"\n'
                                                                                              'rock_vs = 800.0'))
    with pytest.raises(config.ConfigError, match=r'\[boundary\] rock_density is missing'):
        config.load(path)
    rigid = write(tmp_path, name="rigid.toml")
    rigid.write_text(rigid.read_text().replace('[boundary]', '[boundary]\nrock_vs = 800.0'))
    with pytest.raises(config.ConfigError, match=r'rock_vs = 800.0: needs base = "compliant" \(base is "rigid"'):
        config.load(rigid)


def test_plot_redraws_a_compare_directory(tmp_path, capsys):
    a = write(tmp_path, 'direction = "z"', lateral="pressure", duration=0.03, name="a.toml")
    b = write(tmp_path, 'direction = "z"', lateral="pressure", duration=0.03, name="b.toml")
    b.write_text(b.read_text().replace("shear_modulus = 50e6", "shear_modulus = 80e6"))
    out = tmp_path / "cmp"
    assert cli.main(["compare", str(a), str(b), "--out", str(out)]) == 0
    for f in [*out.glob("*.png"), *out.glob("*.pdf"), out / "summary.html", *out.glob("*/figures/*")]:
        f.unlink()
    assert cli.main(["plot", str(out)]) == 0
    for name in ("stress_paths", "accelerations", "profiles", "p_effective", "spectra"):
        assert (out / f"{name}.png").is_file() and (out / f"{name}.pdf").is_file(), name
        assert (out / "a" / "figures" / "spectra.pdf").is_file()
    page = (out / "summary.html").read_text()
    assert "material.shear_modulus" in page and "50000000.0" in page and "80000000.0" in page   # the configs' difference
    assert "linear elasticity (verification engine)" in page
    assert cli.main(["plot", str(tmp_path / "nothing")]) == 2
    assert "no results.h5 here or in its sub-directories" in capsys.readouterr().err


def test_plot_of_a_run_directory_still_works(tmp_path):
    from fvm.app import run
    out = run.run(write(tmp_path, duration=0.02), tmp_path / "one")
    assert cli.main(["plot", str(out)]) == 0 and (out / "figures" / "stress_paths.pdf").is_file()


def test_shipped_text_record_example_reads_as_ms2():
    c = config.load(REPO / "configs/example_user_record_ms2.toml")
    m = read_motion(c.motion.file, units=c.motion.units)
    assert m.pga / G_STANDARD == pytest.approx(0.4846, abs=1e-4) and m.meta["units_source"] == "given"
