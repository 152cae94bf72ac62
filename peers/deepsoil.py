"""The DEEPSOIL v6.1 linear-elastic example (pystrata's ``ds-example-2a-le.xlsx``) as SI arrays.

The workbook (``data/reference/deepsoil_example2_le/``, see data/PROVENANCE.md) is read in
place with openpyxl; nothing is copied. Model (from PROVENANCE.md, not stored in the workbook):
one 20 m soil layer, Vs 500 m/s, unit weight 20 kN/m^3, no damping, over elastic rock Vs 760 m/s,
25 kN/m^3, 2 % damping; ``ChiChi.txt`` applied as outcrop motion.

Columns taken (row 1 holds the headers, which are checked; data from row 2; blank cells end a
column). Accelerations in g are converted with ``g`` (default 9.80665 m/s^2; convert back with
the same value, so ratios do not depend on it):

=================  ===========================  ====================================  ==========
field              sheet, column                header in the workbook                SI unit
=================  ===========================  ====================================  ==========
time               Layer1 A                     Time (sec)                            s
surface_acc        Layer1 B                     Accel (g)                             m/s^2
layer_strain       Layer1 C                     Strain (%)  (/100)                    -
layer_stress_ratio Layer1 D                     Stress (shear/eff. vert.)             -
surface_arias      Layer1 E                     Arias Intensity (m/s)                 m/s
periods            Layer1 G                     Period (sec)                          s
surface_psa        Layer1 H                     PSA (g), 5 % damped                   m/s^2
freq               Layer1 J                     Frequency (Hz)                        Hz
surface_fas        Layer1 K                     Amplitude (g-sec)                     m/s
amp_ratio          Layer1 L                     Amp. Ratio (surface/input)            -
input_time         Input Motion A               Time (sec)                            s
input_acc          Input Motion B               Accel (g)                             m/s^2
input_periods      Input Motion D               Period (sec)                          s
input_psa          Input Motion E               PSA (g)                               m/s^2
input_freq         Input Motion G               Frequency (Hz)                        Hz
input_fas          Input Motion H               Amplitude (g-sec)                     m/s
=================  ===========================  ====================================  ==========

What the columns are (checked by tests/test_spectra.py and tests/test_motion.py):

* Layer1 is the top of layer 1, i.e. the ground surface: its acceleration peak equals the
  Profile sheet's PGA at depth 0. Its strain and stress ratio are those of layer 1 (reported at
  mid-layer, depth 10 m, where the Profile sheet gives their maxima); stress ratio = shear stress /
  effective vertical stress (101.98 kPa there), and shear stress = G * strain with
  G = rho Vs^2 (rho = 20 kN/m^3 / g).
* Input Motion is ``ChiChi.txt`` (outcrop) unchanged, re-timed to start at t = 0 (the text file
  starts at 0.005 s).
* Fourier amplitudes: |FFT| * dt of the record zero-padded to 32768 points (df = 1/163.84 Hz),
  zero frequency dropped, not smoothed. amp_ratio = surface_fas / input_fas (unsmoothed); its
  maximum (1.90 at 6.30 Hz) is the first mode, Vs/(4H) = 6.25 Hz, with the impedance ratio
  (25 * 760)/(20 * 500) = 1.9.
* Arias intensity: cumulative, pi/(2g) * integral a^2 dt.
* 113 periods log-spaced 0.01-10 s; PSA is 5 %-damped pseudo-spectral acceleration.

Profile sheet (one row per quantity; depths in m): effective vertical stress (A depth, B kPa),
PGA (D depth, E g), maximum displacement (G depth, H m), maximum strain (J depth, K %), maximum
stress ratio (M depth, N). Returned in :attr:`DeepsoilExample.profile` as (depth [m], value [SI]).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvm.spec import data
from fvm.site.motion import G_STANDARD, GroundMotion

DEFAULT_PATH = data.path("reference", "deepsoil_example2_le", "ds-example-2a-le.xlsx")

#: the model of the example (PROVENANCE.md; SI units). Not read from the workbook.
MODEL = {
    "layer_thickness": 20.0,  # m
    "soil_vs": 500.0,  # m/s
    "soil_unit_weight": 20.0e3,  # N/m^3
    "soil_damping": 0.0,
    "rock_vs": 760.0,  # m/s
    "rock_unit_weight": 25.0e3,  # N/m^3
    "rock_damping": 0.02,
    "input": "ChiChi.txt as outcrop motion (compliant base)",
}

# field: (sheet, column letter, expected header, factor kind)
_COLUMNS = {
    "time": ("Layer1", "A", "Time (sec)", "1"),
    "surface_acc": ("Layer1", "B", "Accel (g)", "g"),
    "layer_strain": ("Layer1", "C", "Strain (%)", "%"),
    "layer_stress_ratio": ("Layer1", "D", "Stress (shear/eff. vert.)", "1"),
    "surface_arias": ("Layer1", "E", "Arias Intensity (m/s)", "1"),
    "periods": ("Layer1", "G", "Period (sec)", "1"),
    "surface_psa": ("Layer1", "H", "PSA (g)", "g"),
    "freq": ("Layer1", "J", "Frequency (Hz)", "1"),
    "surface_fas": ("Layer1", "K", "Amplitude (g-sec)", "g"),
    "amp_ratio": ("Layer1", "L", "Amp. Ratio (surface/input)", "1"),
    "input_time": ("Input Motion", "A", "Time (sec)", "1"),
    "input_acc": ("Input Motion", "B", "Accel (g)", "g"),
    "input_periods": ("Input Motion", "D", "Period (sec)", "1"),
    "input_psa": ("Input Motion", "E", "PSA (g)", "g"),
    "input_freq": ("Input Motion", "G", "Frequency (Hz)", "1"),
    "input_fas": ("Input Motion", "H", "Amplitude (g-sec)", "g"),
}
# profile quantity: (depth column, value column, header of value column in row 2, factor kind)
_PROFILE = {
    "sigma_v_eff": ("A", "B", "Stress(kPa)", "kPa"),
    "pga": ("D", "E", "PGA (g)", "g"),
    "max_displacement": ("G", "H", "Displacement(m)", "1"),
    "max_strain": ("J", "K", "Strain (%)", "%"),
    "max_stress_ratio": ("M", "N", "Stress Ratio (shear/eff. vert.)", "1"),
}


@dataclass
class DeepsoilExample:
    """Arrays of the DEEPSOIL example in SI units; see the module docstring for each column."""

    time: np.ndarray
    surface_acc: np.ndarray
    layer_strain: np.ndarray
    layer_stress_ratio: np.ndarray
    surface_arias: np.ndarray
    periods: np.ndarray
    surface_psa: np.ndarray
    freq: np.ndarray
    surface_fas: np.ndarray
    amp_ratio: np.ndarray
    input_time: np.ndarray
    input_acc: np.ndarray
    input_periods: np.ndarray
    input_psa: np.ndarray
    input_freq: np.ndarray
    input_fas: np.ndarray
    profile: dict = field(default_factory=dict)
    model: dict = field(default_factory=lambda: dict(MODEL))
    source: str = ""

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0])

    def input_motion(self) -> GroundMotion:
        return GroundMotion(self.dt, self.input_acc, "DEEPSOIL input (ChiChi)", self.source)

    def surface_motion(self) -> GroundMotion:
        return GroundMotion(self.dt, self.surface_acc, "DEEPSOIL surface", self.source)


def _col_index(letter: str) -> int:
    return ord(letter) - ord("A")


def load_deepsoil_example(path=DEFAULT_PATH, g: float = G_STANDARD) -> DeepsoilExample:
    """Read the workbook at ``path``; accelerations in g become m/s^2 with ``g``."""
    try:
        import openpyxl
    except ImportError as exc:  # pragma: no cover - Debian python3-openpyxl
        raise ImportError("load_deepsoil_example needs openpyxl (apt-get install python3-openpyxl)") from exc
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: DEEPSOIL workbook not found")
    factors = {"1": 1.0, "g": float(g), "%": 0.01, "kPa": 1e3}
    wb = openpyxl.load_workbook(path, read_only=True, data_only=True)
    try:
        sheets = {}
        for name in {c[0] for c in _COLUMNS.values()} | {"Profile"}:
            if name not in wb.sheetnames:
                raise ValueError(f"{path}: sheet {name!r} missing (has {wb.sheetnames})")
            sheets[name] = list(wb[name].iter_rows(values_only=True))
    finally:
        wb.close()
    data = {}
    for key, (sheet, letter, header, kind) in _COLUMNS.items():
        rows, j = sheets[sheet], _col_index(letter)
        got = rows[0][j] if j < len(rows[0]) else None
        if got != header:
            raise ValueError(f"{path}: {sheet}!{letter}1 is {got!r}, expected {header!r}")
        values = []
        for r in rows[1:]:
            v = r[j] if j < len(r) else None
            if v is None:
                break
            values.append(float(v))
        data[key] = np.array(values) * factors[kind]
    prof_rows = sheets["Profile"]
    profile = {}
    for key, (dcol, vcol, header, kind) in _PROFILE.items():
        jd, jv = _col_index(dcol), _col_index(vcol)
        if prof_rows[1][jv] != header:
            raise ValueError(f"{path}: Profile!{vcol}2 is {prof_rows[1][jv]!r}, expected {header!r}")
        pts = [(float(r[jd]), float(r[jv]) * factors[kind]) for r in prof_rows[2:]
               if jv < len(r) and r[jv] is not None]
        profile[key] = pts[0] if len(pts) == 1 else pts
    return DeepsoilExample(**data, profile=profile, source=str(path))
