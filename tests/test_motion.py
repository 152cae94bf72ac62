"""Ground-motion reading and processing (fvm.site.motion).

References: PROVENANCE.md (NPTS, DT, PGA of the shipped records), DEEPSOIL's copy of the ChiChi
input in its workbook, closed-form integrals of sines and polynomials, Arias intensity of a sine.
"""

import numpy as np
import pytest

from fvm.site.motion import G_STANDARD, GroundMotion, read_motion

from conftest import DATA
MOTIONS = DATA / "ground_motions"
XLSX = DATA / "reference" / "deepsoil_example2_le" / "ds-example-2a-le.xlsx"


# ---------------------------------------------------------------- shipped records
@pytest.mark.parametrize("name, npts, dt, pga_g, rel", [
    ("RSN763_LOMAP_GIL067.AT2", 7999, 0.005, 0.3585, 5e-4),  # PROVENANCE: PGA 0.3585 g
    ("NIS090.AT2", 4096, 0.01, 0.503, 1e-3),                 # PROVENANCE: PGA 0.503 g
    ("ChiChi.txt", 11800, 0.005, None, None),
])
def test_shipped_records(name, npts, dt, pga_g, rel):
    m = read_motion(MOTIONS / name)
    assert m.npts == npts
    assert m.dt == pytest.approx(dt, rel=1e-12)
    if pga_g is not None:
        assert m.meta["units_in_file"] == "g"
        assert m.pga / G_STANDARD == pytest.approx(pga_g, rel=rel)
    assert m.name


def test_chichi_equals_deepsoil_input_motion():
    """DEEPSOIL's workbook holds the ChiChi record it was given; our text reader must agree."""
    from peers.deepsoil import load_deepsoil_example
    ex = load_deepsoil_example(XLSX)
    m = read_motion(MOTIONS / "ChiChi.txt")
    assert m.meta["t_start_file"] == pytest.approx(0.005)
    assert m.npts == ex.input_acc.size
    np.testing.assert_allclose(m.acc, ex.input_acc, rtol=1e-12, atol=0)
    np.testing.assert_allclose(m.time, ex.input_time, atol=1e-9)


def test_text_units_argument(tmp_path):
    f = tmp_path / "cm.txt"
    t = np.arange(50) * 0.01
    np.savetxt(f, np.column_stack([t, 100 * np.sin(t)]))
    m = read_motion(f, units="cm/s2")
    np.testing.assert_allclose(m.acc, np.sin(t), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(read_motion(f).acc, 100 * np.sin(t) * G_STANDARD, rtol=1e-12)


def test_at2_cm_units(tmp_path):
    f = tmp_path / "cm.AT2"
    f.write_text("PEER\nrec\nACCELERATION TIME SERIES IN UNITS OF CM/S/S\nNPTS=  4, DT= .01 SEC\n"
                 "1. 2.\n-3. 4.\n")
    m = read_motion(f)
    np.testing.assert_allclose(m.acc, [0.01, 0.02, -0.03, 0.04])


# ---------------------------------------------------------------- integration, Arias
def test_integrals_of_a_sine_match_closed_form():
    w, dt = 2 * np.pi * 1.5, 0.001
    t = np.arange(4001) * dt
    m = GroundMotion(dt, np.sin(w * t))
    v_exact = (1 - np.cos(w * t)) / w
    d_exact = t / w - np.sin(w * t) / w**2
    assert np.max(np.abs(m.velocity() - v_exact)) < 1e-4 * np.max(np.abs(v_exact))
    assert np.max(np.abs(m.displacement() - d_exact)) < 1e-4 * np.max(np.abs(d_exact))


def test_arias_intensity_of_a_sine():
    A, f, dt = 3.0, 2.0, 0.001
    t = np.arange(int(10 / dt) + 1) * dt  # 20 whole cycles
    m = GroundMotion(dt, A * np.sin(2 * np.pi * f * t))
    assert m.arias_intensity() == pytest.approx(np.pi / (2 * G_STANDARD) * A**2 * 10 / 2, rel=1e-6)
    cum = m.arias_intensity(cumulative=True)
    assert cum[0] == 0 and np.all(np.diff(cum) >= 0) and cum[-1] == pytest.approx(m.arias_intensity())


# ---------------------------------------------------------------- scaling
def test_scaled_to_pga():
    m = read_motion(MOTIONS / "RSN763_LOMAP_GIL067.AT2")
    s = m.scaled_to_pga(0.8 * G_STANDARD)
    assert s.pga == pytest.approx(0.8 * G_STANDARD, rel=1e-12)
    k = 0.8 * G_STANDARD / m.pga
    np.testing.assert_allclose(s.acc, k * m.acc, rtol=1e-12)
    assert s.arias_intensity() == pytest.approx(k**2 * m.arias_intensity(), rel=1e-10)
    assert s.dt == m.dt and s.npts == m.npts


@pytest.mark.parametrize("target", [0.0, -1.0, float("nan")])
def test_scaled_to_pga_rejects_bad_target(target):
    m = GroundMotion(0.01, [0.0, 1.0, -2.0])
    with pytest.raises(ValueError, match="target_pga_m_s2"):
        m.scaled_to_pga(target)


def test_scaled_to_pga_rejects_zero_record():
    with pytest.raises(ValueError, match="all zeros"):
        GroundMotion(0.01, np.zeros(10), name="quiet").scaled_to_pga(1.0)


# ---------------------------------------------------------------- baseline correction
def _clean_motion(dt=0.005, T=20.0):
    """Acceleration of the displacement d = 0.05 sin^2(pi t/T) (sin 4 pi t + 0.5 sin 10 pi t) [m],
    which starts and ends at rest; returns (t, a, d) with d in closed form [m]."""
    t = np.arange(int(round(T / dt)) + 1) * dt
    k = 2 * np.pi / T
    w, w1, w2 = (1 - np.cos(k * t)) / 2, k / 2 * np.sin(k * t), k**2 / 2 * np.cos(k * t)
    s = np.sin(4 * np.pi * t) + 0.5 * np.sin(10 * np.pi * t)
    s1 = 4 * np.pi * np.cos(4 * np.pi * t) + 5 * np.pi * np.cos(10 * np.pi * t)
    s2 = -(4 * np.pi) ** 2 * np.sin(4 * np.pi * t) - 0.5 * (10 * np.pi) ** 2 * np.sin(10 * np.pi * t)
    return t, 0.05 * (w2 * s + 2 * w1 * s1 + w * s2), 0.05 * w * s


def test_baseline_removes_polynomial_drift():
    dt, T = 0.005, 20.0
    t, a_clean, d_exact = _clean_motion(dt, T)
    clean = GroundMotion(dt, a_clean)
    # trapezoid double integration: relative error ~ (w dt)^2 / 12 = 0.2 % at 5 Hz
    assert np.max(np.abs(clean.displacement() - d_exact)) < 4e-3 * np.max(np.abs(d_exact))
    # drift displacement p(t) = 0.02 t^2 + 1e-3 t^3 (m): its second derivative added to acc
    drifted = GroundMotion(dt, a_clean + 0.04 + 6e-3 * t)
    assert abs(drifted.displacement()[-1]) > 10.0  # metres of spurious drift
    corr = drifted.baseline_corrected()
    v, d = corr.velocity(), corr.displacement()
    assert abs(v[-1]) < 1e-10 and abs(d[-1]) < 1e-10
    assert np.max(np.abs(d - d_exact)) < 0.01 * np.max(np.abs(d_exact))
    assert np.max(np.abs(corr.acc - a_clean)) < 0.01 * np.max(np.abs(a_clean))
    assert v[0] == 0.0 and d[0] == 0.0


def test_baseline_of_real_record_with_offset():
    """A 1 mg acceleration offset (a classic baseline shift) is removed from RSN763."""
    m = read_motion(MOTIONS / "RSN763_LOMAP_GIL067.AT2")
    shifted = GroundMotion(m.dt, m.acc + 1e-3 * G_STANDARD)
    assert abs(shifted.displacement()[-1]) > 5.0
    ref, corr = m.baseline_corrected(), shifted.baseline_corrected()
    assert abs(corr.velocity()[-1]) < 1e-9 and abs(corr.displacement()[-1]) < 1e-9
    d_ref = ref.displacement()
    assert np.max(np.abs(corr.displacement() - d_ref)) < 0.02 * np.max(np.abs(d_ref))
    assert abs(corr.pga - m.pga) < 0.01 * m.pga


def test_baseline_degree_validated():
    with pytest.raises(ValueError, match="degree"):
        GroundMotion(0.01, np.ones(10)).baseline_corrected(degree=2)


# ---------------------------------------------------------------- windows and resampling
def test_window_and_taper():
    m = read_motion(MOTIONS / "RSN763_LOMAP_GIL067.AT2")
    w = m.window(10.0, 20.0)
    assert w.npts == 2001 and w.dt == m.dt
    assert w.acc[0] == m.acc[2000] and w.acc[-1] == m.acc[4000]
    tw = m.window(10.0, 20.0, taper=1.0)
    assert tw.acc[0] == 0.0 and abs(tw.acc[-1]) < 1e-4 * m.pga
    np.testing.assert_array_equal(tw.acc[200:1801], w.acc[200:1801])
    assert np.all(np.abs(tw.acc) <= np.abs(w.acc) + 1e-15)
    for bad in [(5.0, 5.0), (-1.0, 3.0), (50.0, 60.0)]:
        with pytest.raises(ValueError, match="window"):
            m.window(*bad)
    with pytest.raises(ValueError, match="taper"):
        m.window(10.0, 20.0, taper=6.0)


def ricker_config(tmp_path, **motion):
    """A 10 Hz Ricker pulse peaking at 0.15 s (0.3 g), 2 s long at dt 1 ms, as a config's [motion]
    with the defaults (taper 0.2 s, baseline correction) but for ``motion``; (config, record in m/s^2)."""
    from fvm.spec import config
    t = np.arange(2001) * 1e-3
    x = (np.pi * 10.0 * (t - 0.15)) ** 2
    a = 0.3 * (1 - 2 * x) * np.exp(-x)                    # g; |a(0)| = 3e-9 g: at rest
    np.savetxt(tmp_path / "ricker.txt", np.column_stack([t, a]))
    c = config.parse({"motion": {"file": str(tmp_path / "ricker.txt"), **motion},
                      "material": {"shear_modulus": 1e7, "poisson": 0.3}})
    return c, a * G_STANDARD


def test_a_pulse_near_the_start_of_a_whole_record_keeps_its_peak(tmp_path):
    """Issue 22 item 6: the default taper ramped the whole record's first 0.2 s, cutting this pulse's
    peak by 15.8 %. Its start is at rest, so it is no longer ramped. Tolerances: without the baseline
    correction nothing else touches the record (round-off); with it, the applied motion is the
    project's correction of the untouched record, bit for bit, and the peak moves by that correction
    alone (6e-5 of it here: the pulse's displacement, a bump of 1/(2 pi^2 f^2) = 5e-4 s^2 times its
    peak, is what the polynomial fits); 1e-4 allows it and nothing of the 15.8 % cut."""
    from fvm.site.column import describe_motion, prepare_motion
    c, a = ricker_config(tmp_path, baseline=False)
    m = prepare_motion(c)
    assert m.meta["ramps"] == (0.0, 0.2)          # the end is quiet: ramped (cuts nothing)
    np.testing.assert_allclose(m.acc, a, rtol=0, atol=1e-12 * np.abs(a).max())
    c, a = ricker_config(tmp_path)
    m = prepare_motion(c)
    expected = GroundMotion(1e-3, a).window(0.0, 2.0, 0.2, ramp=(False, True)).baseline_corrected(taper=0.2)
    np.testing.assert_array_equal(m.acc, expected.acc)
    assert abs(m.pga / np.abs(a).max() - 1) < 1e-4
    text = describe_motion(m)
    assert "taper: none at the start (the record starts at rest), 0.2 s at the end" in text
    assert f"PGA {m.pga / G_STANDARD:.4g} g = {m.pga:.4g} m/s2" in text


@pytest.mark.parametrize("cut", [{"window": [0.0, 1.0]}, {"strongest": 0.5}])
def test_a_window_cut_out_of_a_record_keeps_its_ramps(tmp_path, cut):
    from fvm.site.column import describe_motion, prepare_motion
    c, a = ricker_config(tmp_path, **cut)
    m = prepare_motion(c)
    assert m.meta["ramps"] == (0.2, 0.2) and m.acc[0] == 0.0 and m.acc[-1] == 0.0
    assert m.pga < 0.9 * np.abs(a).max()          # the ramp over the pulse: what a cut asks for
    assert "taper: 0.2 s at the start, 0.2 s at the end" in describe_motion(m)


def test_whole_record_ramps_an_end_that_is_not_at_rest():
    t = np.arange(1001) * 0.01
    m = GroundMotion(0.01, np.cos(2 * np.pi * t))   # full amplitude at both ends
    assert m.end_ramps(0.2) == (True, True)
    assert GroundMotion(0.01, np.sin(2 * np.pi * t)).end_ramps(0.2) == (False, False)   # at rest, not quiet
    w = m.window(0.0, m.duration, 0.2, ramp=m.end_ramps(0.2))
    assert w.acc[0] == 0.0 and w.acc[-1] == 0.0


def test_strongest_window_finds_the_burst():
    dt = 0.01
    t = np.arange(6001) * dt
    rng = np.random.default_rng(1)
    a = 0.01 * rng.standard_normal(t.size)
    burst = (t >= 31.0) & (t <= 33.0)
    a[burst] += np.sin(2 * np.pi * 3 * t[burst])
    m = GroundMotion(dt, a)
    w = m.strongest_window(5.0)
    t0, t1 = w.meta["window"]
    assert t1 - t0 == pytest.approx(5.0)
    assert t0 <= 31.0 and t1 >= 33.0
    assert w.arias_intensity() > 0.95 * m.arias_intensity()
    with pytest.raises(ValueError, match="duration"):
        m.strongest_window(0.0)


def test_resampled_fft_and_linear():
    dt = 0.01
    t = np.arange(2001) * dt
    f = 2.0
    m = GroundMotion(dt, np.sin(2 * np.pi * f * t) * np.sin(np.pi * t / t[-1]) ** 2)
    exact = lambda tt: np.sin(2 * np.pi * f * tt) * np.sin(np.pi * tt / t[-1]) ** 2  # noqa: E731
    fine = m.resampled(0.0025)
    assert fine.dt == 0.0025 and fine.npts == 8001
    assert np.max(np.abs(fine.acc - exact(fine.time))) < 1e-3
    lin = m.resampled(0.0025, method="linear")
    assert np.max(np.abs(lin.acc - exact(lin.time))) < 2e-3
    # coarsening removes content above the new Nyquist frequency (25 Hz at dt = 0.02 s)
    hf = GroundMotion(0.005, np.concatenate([exact(np.arange(8001) * 0.005 / 4)]) +
                      0.5 * np.sin(2 * np.pi * 40.0 * np.arange(8001) * 0.005))
    coarse = hf.resampled(0.02)
    low = exact(coarse.time / 4)
    inner = slice(20, -20)
    assert np.max(np.abs(coarse.acc[inner] - low[inner])) < 0.02
    with pytest.raises(ValueError, match="dt"):
        m.resampled(-0.01)


# ---------------------------------------------------------------- boundary histories
def test_history_interpolates_and_stops():
    t, a, _ = _clean_motion(0.01, 10.0)
    m = GroundMotion(0.01, a).baseline_corrected()
    for kind, series in [("acceleration", m.acc), ("velocity", m.velocity()),
                         ("displacement", m.displacement())]:
        h = m.history(kind)
        assert h(0.373) == pytest.approx(0.7 * series[37] + 0.3 * series[38], rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(h(m.time), series, rtol=1e-12, atol=1e-15)
        q = np.array([-1.0, 0.123, 5.555, m.duration + 0.5])
        np.testing.assert_allclose(h(q), [h(x) for x in q], rtol=1e-12, atol=1e-15)
        assert h(-0.5) == 0.0 and h(m.duration + 1e-6) == 0.0
    # velocity history of a sine matches its closed-form integral between samples
    w = 2 * np.pi
    s = GroundMotion(0.001, np.sin(w * np.arange(3001) * 0.001))
    hv = s.history("velocity")
    tq = np.linspace(0.0, 3.0, 777)
    np.testing.assert_allclose(hv(tq), (1 - np.cos(w * tq)) / w, atol=1e-5)


def test_history_hold_continues_at_rest_acceleration():
    m = GroundMotion(0.1, [0.0, 1.0, 1.0, 0.0])  # ends with velocity 0.2 m/s
    hv, hd = m.history("velocity", after_end="hold"), m.history("displacement", after_end="hold")
    v_end, d_end = m.velocity()[-1], m.displacement()[-1]
    assert v_end == pytest.approx(0.2)
    assert hv(10.0) == pytest.approx(v_end)
    assert hd(m.duration + 2.0) == pytest.approx(d_end + 2.0 * v_end)
    with pytest.raises(ValueError, match="kind"):
        m.history("jerk")
    with pytest.raises(ValueError, match="after_end"):
        m.history("velocity", after_end="wrap")


# ---------------------------------------------------------------- malformed input
def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


NGA = "PEER NGA STRONG MOTION DATABASE RECORD\nTest, 1999\nACCELERATION TIME SERIES IN UNITS OF G\n"

MALFORMED = [
    # (file name, content, exception, fragments the message must contain)
    ("empty.AT2", "", ValueError, ["empty"]),
    ("blank.txt", "\n   \n", ValueError, ["empty"]),
    ("noheader.AT2", NGA + "  .1  .2  .3\n", ValueError, ["NPTS", "header"]),
    ("garbled.AT2", NGA + "NPTS=  abc, DT=  .0050 SEC\n .1 .2\n", ValueError, ["line 4", "NPTS", "'abc'"]),
    ("garbled2.AT2", NGA + "NPTS  DT  whatever\n .1 .2\n", ValueError, ["line 4", "garbled"]),
    ("mismatch.AT2", NGA + "NPTS=  5, DT= .01 SEC\n .1 .2 .3\n .4\n", ValueError, ["NPTS=5", "4 values"]),
    ("nonnum.AT2", NGA + "NPTS=  4, DT= .01 SEC\n .1 .2\n .3 x.4\n", ValueError, ["line 6", "'x.4'"]),
    ("nan.AT2", NGA + "NPTS=  2, DT= .01 SEC\n .1 nan\n", ValueError, ["line 5", "not finite"]),
    ("dtzero.AT2", NGA + "NPTS=  2, DT= 0.0 SEC\n .1 .2\n", ValueError, ["line 4", "DT", "> 0"]),
    ("dtneg_old.AT2", "PEER\nKOBE\nUNITS OF G\n3   -0.0100    NPTS, DT\n .1 .2 .3\n", ValueError,
     ["line 4", "DT=-0.0100"]),
    ("nonuniform.txt", "0.00 0.1\n0.01 0.2\n0.02 0.3\n0.05 0.1\n0.06 0.0\n", ValueError,
     ["line 4", "non-uniform"]),
    ("decreasing.txt", "0.00 0.1\n0.01 0.2\n0.00 0.3\n", ValueError, ["line 3", "dt <= 0"]),
    ("threecol.txt", "0.00 0.1\n0.01 0.2 7\n", ValueError, ["line 2", "2 columns"]),
    ("badvalue.txt", "0.00 0.1\n0.01 abc\n0.02 0.3\n", ValueError, ["line 2", "acceleration", "'abc'"]),
    ("hdrmismatch.txt", "5  0.01\n0.01 0.1\n0.02 0.2\n0.03 0.3\n", ValueError,
     ["line 1", "NPTS=5", "3 data rows"]),
    ("units.AT2", NGA + "NPTS=  2, DT= .01 SEC\n .1 .2\n", ValueError, ["units='m/s2'", "contradicts"]),
]


@pytest.mark.parametrize("name, text, exc, fragments", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_records_are_rejected(tmp_path, name, text, exc, fragments):
    p = _write(tmp_path, name, text)
    with pytest.raises(exc) as err:
        read_motion(p, units="m/s2" if name == "units.AT2" else None)
    msg = str(err.value)
    assert name in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"


def test_missing_file_and_bad_units(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.AT2"):
        read_motion(tmp_path / "nowhere.AT2")
    p = _write(tmp_path, "ok.txt", "0 0.1\n0.01 0.2\n0.02 0.3\n")
    with pytest.raises(ValueError, match="units='furlongs'"):
        read_motion(p, units="furlongs")
    binary = tmp_path / "bin.AT2"
    binary.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(ValueError, match="not a text file"):
        read_motion(binary)


@pytest.mark.parametrize("dt, acc, frag", [(0.0, [1, 2], "dt=0.0"), (-0.01, [1, 2], "dt=-0.01"),
                                           (0.01, [1.0], "2 samples"), (0.01, [1, np.nan], "acc[1]")])
def test_groundmotion_validates(dt, acc, frag):
    with pytest.raises(ValueError, match=frag.replace("[", r"\[").replace("]", r"\]")):
        GroundMotion(dt, acc)
