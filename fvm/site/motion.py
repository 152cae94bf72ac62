"""Earthquake ground motions: reading, scaling, windowing, baseline correction, histories.

A :class:`GroundMotion` is a uniformly sampled acceleration record in m/s^2; sample ``i`` is at
``t = i * dt`` seconds (the first sample is put at t = 0, as DEEPSOIL does, whatever the first
time in the file; the file's start time is kept in ``meta['t_start_file']``). Positive
acceleration is along the positive axis the record is applied to.

Readers (:func:`read_motion`):

* PEER AT2, NGA header ``NPTS=   7999, DT=   .0050 SEC`` or the older ``4096  0.0100  NPTS, DT``,
  values in any number of columns after the header line; units from the header
  (``UNITS OF G`` -> g, ``CM/S/S``/``CM/SEC/SEC``/``CM/S^2`` -> cm/s^2, ``M/S/S`` -> m/s^2);
* two-column text ``time  acceleration`` (``#`` comments allowed), optionally after one header line
  ``NPTS  DT`` (e.g. ``11800  0.005``) or one non-numeric title line; units ``g`` unless told.

``meta['units_source']`` says where the units came from: ``header`` (AT2), ``given`` (the caller's
``units``) or ``default`` (a text record read as g: ``fvm check`` warns).

Integration (:meth:`GroundMotion.velocity`, :meth:`GroundMotion.displacement`) is the cumulative
trapezoid rule from rest (v(0) = d(0) = 0).
"""
from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path

import numpy as np

G_STANDARD = 9.80665  # m/s^2, standard gravity used for every unit conversion here
# The whole record's ramps (GroundMotion.end_ramps): an end is at rest when its sample's |a| <= AT_REST x PGA,
# quiet when every |a| within the ramp is. An end at rest but not quiet (a pulse within the ramp) is not
# ramped: the ramp would cut the record's own content, and the step from rest it leaves is at most 1 % of
# the peak (its response, a step's dynamic amplification being at most 2, within 2 % of the peak's). A
# quiet end is ramped: that changes the record by at most 1 % of the peak there and leaves no step. The
# shipped accelerograms start and end quiet (pre-event noise below 0.25 % of their PGA over 0.2 s).
AT_REST = 0.01

UNIT_FACTORS = {"g": G_STANDARD, "m/s2": 1.0, "cm/s2": 0.01, "gal": 0.01}
_UNIT_ALIASES = {
    "g": "g", "m/s2": "m/s2", "m/s^2": "m/s2", "m/s/s": "m/s2", "si": "m/s2",
    "cm/s2": "cm/s2", "cm/s^2": "cm/s2", "cm/s/s": "cm/s2", "gal": "cm/s2",
}

_NGA_HEADER = re.compile(r"NPTS\s*=\s*([-+\w.]+)\s*,?\s*DT\s*=\s*([-+\w.]+)", re.IGNORECASE)
_OLD_HEADER = re.compile(r"^\s*(\S+)\s+(\S+)\s+NPTS\s*,?\s*DT\b", re.IGNORECASE)
_AT2_UNITS = [
    (re.compile(r"UNITS\s+OF\s+G\b", re.I), "g"),
    (re.compile(r"\bCM\s*/\s*S(EC)?\s*(/\s*S(EC)?|\^?\s*2|\*\*2)", re.I), "cm/s2"),
    (re.compile(r"(?<!C)\bM\s*/\s*S(EC)?\s*(/\s*S(EC)?|\^?\s*2|\*\*2)", re.I), "m/s2"),
]


def _unit_factor(units: str, where: str) -> tuple[str, float]:
    key = _UNIT_ALIASES.get(str(units).strip().lower().replace(" ", ""))
    if key is None:
        raise ValueError(f"{where}: units={units!r} not understood (use 'g', 'm/s2' or 'cm/s2')")
    return key, UNIT_FACTORS[key]


class GroundMotion:
    """Uniformly sampled acceleration record.

    Parameters: ``dt`` time step [s] (> 0); ``acc`` acceleration [m/s^2], 1-D, finite, >= 2
    samples; ``name`` and ``source`` free text; ``meta`` a dict of extra information.
    Operations return new motions; the acceleration array is read-only.
    """

    def __init__(self, dt: float, acc, name: str = "", source: str = "", meta: dict | None = None):
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f"GroundMotion: dt={dt!r} is not a number") from None
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"GroundMotion: dt={dt!r} must be a finite positive time step in s")
        a = np.array(acc, dtype=float)
        if a.ndim != 1 or a.size < 2:
            raise ValueError(f"GroundMotion: acc must be 1-D with >= 2 samples, got shape {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"GroundMotion: acc[{bad[0]}]={a[bad[0]]!r} is not finite")
        a.setflags(write=False)
        self.dt = dt
        self.acc = a
        self.name = name
        self.source = source
        self.meta = dict(meta or {})

    # ---------------------------------------------------------------- basic quantities
    @property
    def npts(self) -> int:
        return self.acc.size

    @property
    def duration(self) -> float:
        """Time of the last sample, (npts - 1) dt [s]."""
        return (self.npts - 1) * self.dt

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.npts) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration max|a| [m/s^2]."""
        return float(np.max(np.abs(self.acc)))

    def velocity(self) -> np.ndarray:
        """Velocity [m/s], cumulative trapezoid of the acceleration from v(0) = 0."""
        return _cumtrapz(self.acc, self.dt)

    def displacement(self) -> np.ndarray:
        """Displacement [m], cumulative trapezoid of :meth:`velocity` from d(0) = 0."""
        return _cumtrapz(self.velocity(), self.dt)

    def arias_intensity(self, cumulative: bool = False):
        """Arias intensity I_a = pi / (2 g) * integral a^2 dt [m/s] (trapezoid, g = 9.80665).

        ``cumulative=True`` returns the running integral at every sample instead of the total.
        """
        ia = math.pi / (2.0 * G_STANDARD) * _cumtrapz(self.acc**2, self.dt)
        return ia if cumulative else float(ia[-1])

    def _derived(self, acc, dt=None, **meta) -> "GroundMotion":
        m = dict(self.meta)
        m.update(meta)
        return GroundMotion(self.dt if dt is None else dt, acc, self.name, self.source, m)

    def __repr__(self) -> str:
        return (f"GroundMotion(name={self.name!r}, npts={self.npts}, dt={self.dt:g} s, "
                f"duration={self.duration:g} s, pga={self.pga / G_STANDARD:.4g} g)")

    # ---------------------------------------------------------------- transformations
    def scaled_to_pga(self, target_pga_m_s2: float) -> "GroundMotion":
        """The record multiplied by a constant so that max|a| = ``target_pga_m_s2`` [m/s^2]."""
        target = float(target_pga_m_s2)
        if not math.isfinite(target) or target <= 0.0:
            raise ValueError(f"scaled_to_pga: target_pga_m_s2={target_pga_m_s2!r} must be > 0 (m/s^2)")
        if self.pga == 0.0:
            raise ValueError(f"scaled_to_pga: record {self.name!r} is all zeros, cannot be scaled")
        factor = target / self.pga
        return self._derived(self.acc * factor, scale_factor=self.meta.get("scale_factor", 1.0) * factor)

    def end_ramps(self, taper: float, tolerance: float = AT_REST) -> tuple[bool, bool]:
        """Whether the (start, end) of the record should get a ``taper`` [s] ramp: yes where its
        sample is not at rest (|a| > ``tolerance`` x PGA: the ramp removes the step from rest) or where
        the record is quiet over the whole ramp (every |a| there <= that: the ramp cuts nothing); no
        where it is at rest but not quiet (a pulse within ``taper`` s of it), which a ramp would cut."""
        limit, a = tolerance * self.pga, np.abs(self.acc)
        n = int(round(float(taper) / self.dt)) + 1   # the samples within a ramp
        return tuple(bool(a[i] > limit or a[part].max() <= limit)
                     for i, part in ((0, slice(0, n)), (-1, slice(-n, None))))

    def window(self, t_start: float, t_end: float, taper: float = 0.0, ramp=(True, True)) -> "GroundMotion":
        """Samples with t_start <= t <= t_end, re-timed to start at 0.

        ``taper`` [s]: length of a half-cosine (Hann) ramp applied at each end (0 = none); it must
        not exceed half the window length. ``ramp``: (start, end), which ends get it. The lengths
        applied are ``meta['ramps']`` (s, start and end); ``meta['taper']`` is ``taper``.
        """
        t_start, t_end, taper = float(t_start), float(t_end), float(taper)
        if not (0.0 <= t_start < t_end):
            raise ValueError(f"window: need 0 <= t_start < t_end, got t_start={t_start}, t_end={t_end}")
        if t_start > self.duration:
            raise ValueError(f"window: t_start={t_start} s is after the record end {self.duration} s")
        i0 = int(math.ceil(t_start / self.dt - 1e-9))
        i1 = min(int(math.floor(t_end / self.dt + 1e-9)), self.npts - 1)
        if i1 - i0 < 1:
            raise ValueError(f"window: [{t_start}, {t_end}] s holds fewer than 2 samples (dt={self.dt})")
        a = self.acc[i0:i1 + 1].copy()
        if taper < 0.0 or taper > 0.5 * (i1 - i0) * self.dt + 1e-12:
            raise ValueError(f"window: taper={taper} s must be in [0, half the window length]")
        ramps = tuple(taper if r else 0.0 for r in ramp)
        a *= _ramps(a.size, *(int(round(r / self.dt)) for r in ramps))
        return self._derived(a, window=(i0 * self.dt, i1 * self.dt), taper=taper, ramps=ramps)

    def strongest_window(self, duration: float, taper: float = 0.0) -> "GroundMotion":
        """The window of length ``duration`` [s] holding the largest Arias intensity increase, kept
        whole: the ``taper`` [s] ramps lie outside it, on the record's samples before and after (as
        far as the record reaches), so the motion lasts up to ``duration + 2 taper``."""
        duration, taper = float(duration), float(taper)
        if not (duration > 0.0):
            raise ValueError(f"strongest_window: duration={duration} must be > 0 s")
        if taper < 0.0:
            raise ValueError(f"strongest_window: taper={taper} must be >= 0 s")
        n = int(round(duration / self.dt))
        if n >= self.npts - 1:
            return self.window(0.0, self.duration, taper)
        ia = self.arias_intensity(cumulative=True)
        gain = ia[n:] - ia[:-n]
        i0 = int(np.argmax(gain))
        t0, t1 = i0 * self.dt - taper, (i0 + n) * self.dt + taper
        return self.window(max(0.0, t0), min(self.duration, t1), min(taper, 0.5 * (min(self.duration, t1) - max(0.0, t0))))

    def resampled(self, dt: float, method: str = "fft") -> "GroundMotion":
        """The record at a new time step ``dt`` [s] over the same duration.

        ``method='fft'``: band-limited polyphase interpolation (scipy ``resample_poly``, Kaiser FIR,
        zero padding outside the record, i.e. at rest); when coarsening, content above the new
        Nyquist frequency 1/(2 dt) is removed (anti-aliasing). Needs dt_old/dt_new to be a fraction
        with denominator <= 1000. ``method='linear'``: linear interpolation (no anti-aliasing).
        """
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"resampled: dt={dt!r} must be a finite positive time step in s")
        n_new = int(math.floor(self.duration / dt + 1e-9)) + 1
        if n_new < 2:
            raise ValueError(f"resampled: dt={dt} s is longer than the record ({self.duration} s)")
        t_new = np.arange(n_new) * dt
        if method == "linear":
            return self._derived(np.interp(t_new, self.time, self.acc), dt=dt)
        if method != "fft":
            raise ValueError(f"resampled: method={method!r} must be 'fft' or 'linear'")
        ratio = Fraction(self.dt / dt).limit_denominator(1000)
        if abs(float(ratio) - self.dt / dt) > 1e-9 * self.dt / dt:
            raise ValueError(f"resampled: dt ratio {self.dt}/{dt} is not a simple fraction; "
                             "use method='linear'")
        from scipy.signal import resample_poly
        sig = resample_poly(self.acc, ratio.numerator, ratio.denominator, padtype="constant")
        return self._derived(sig[:n_new], dt=dt)

    def baseline_corrected(self, degree: int = 5, taper: float = 0.0) -> "GroundMotion":
        """Remove low-frequency drift so that velocity and displacement end at zero.

        Method (polynomial fit to displacement, as in standard strong-motion processing): the
        displacement d is obtained by trapezoidal double integration; a polynomial
        p(t) = sum_{k=2..degree} c_k (t/T)^k is fitted to d by least squares, subject to the
        constraints that the corrected displacement and velocity are zero at the last sample;
        p'' is subtracted from the acceleration. p has no constant or linear term, so the corrected
        record still starts from rest (v(0) = d(0) = 0). The fit uses the trapezoid-integrated basis
        functions, so the end conditions hold to round-off for the discrete integrals.

        ``taper`` [s] > 0: the correction p'' is multiplied by the same half-cosine ramps as
        :meth:`window`'s taper, so a tapered window keeps a = 0 at both ends (p''(0) = 2 c_2 / T^2
        alone would put a step back at t = 0).
        """
        degree = int(degree)
        if degree < 3:
            raise ValueError(f"baseline_corrected: degree={degree} must be >= 3 (two end conditions)")
        T = self.duration
        tau = self.time / T
        ks = np.arange(2, degree + 1)
        # second derivative of (t/T)^k in t, and its discrete double integral
        acc_basis = (ks * (ks - 1))[None, :] * tau[:, None] ** (ks - 2)[None, :] / T**2
        acc_basis *= _ramps(self.npts, int(round(float(taper) / self.dt)))[:, None]
        vel_basis = _cumtrapz(acc_basis, self.dt, axis=0)
        dis_basis = _cumtrapz(vel_basis, self.dt, axis=0)
        v, d = self.velocity(), self.displacement()
        # constrained least squares via the KKT system
        scale = np.max(np.abs(dis_basis), axis=0)
        A = dis_basis / scale
        C = np.vstack([dis_basis[-1] / scale, vel_basis[-1] / scale])
        rhs_c = np.array([d[-1], v[-1]])
        nk = ks.size
        K = np.zeros((nk + 2, nk + 2))
        K[:nk, :nk] = A.T @ A
        K[:nk, nk:] = C.T
        K[nk:, :nk] = C
        rhs = np.concatenate([A.T @ d, rhs_c])
        sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        coef = sol[:nk] / scale
        corrected = self.acc - acc_basis @ coef
        return self._derived(corrected, baseline_degree=degree, baseline_taper=float(taper))

    # ---------------------------------------------------------------- boundary histories
    def history(self, kind: str = "acceleration", after_end: str = "zero") -> "MotionHistory":
        """Callable of time t [s] (scalar or array) -> acceleration [m/s^2], velocity [m/s] or
        displacement [m], linearly interpolated between samples.

        Before t = 0 the value is 0 (at rest). After the last sample: ``after_end='zero'`` gives 0
        (meant for baseline-corrected records, whose end velocity and displacement are ~0);
        ``'hold'`` continues consistently with zero acceleration (velocity stays at its end value,
        displacement grows linearly with it).
        """
        series = {"acceleration": lambda: self.acc, "velocity": self.velocity,
                  "displacement": self.displacement}
        if kind not in series:
            raise ValueError(f"history: kind={kind!r} must be one of {sorted(series)}")
        if after_end not in ("zero", "hold"):
            raise ValueError(f"history: after_end={after_end!r} must be 'zero' or 'hold'")
        values = np.array(series[kind](), dtype=float)
        slope_end = float(self.velocity()[-1]) if kind == "displacement" else 0.0
        hold = after_end == "hold" and kind != "acceleration"
        return MotionHistory(self.dt, values, kind, hold, slope_end)


class MotionHistory:
    """Linear interpolation of a sampled history; see :meth:`GroundMotion.history`."""

    def __init__(self, dt: float, values: np.ndarray, kind: str, hold: bool, slope_end: float):
        self.dt = dt
        self.values = values
        self.values.setflags(write=False)
        self.kind = kind
        self.t_end = (values.size - 1) * dt
        self._hold = hold
        self._slope_end = slope_end
        self._list = values.tolist()  # fast scalar access on the time-step hot path
        self._inv_dt = 1.0 / dt

    def __call__(self, t):
        if isinstance(t, (float, int)) or np.ndim(t) == 0:
            t = float(t)
            if t < 0.0:
                return 0.0
            v = self._list
            if t >= self.t_end:
                if self._hold:
                    return v[-1] + self._slope_end * (t - self.t_end)
                return v[-1] if t == self.t_end else 0.0
            x = t * self._inv_dt
            i = int(x)
            if i >= len(v) - 1:
                return v[-1]
            return v[i] + (x - i) * (v[i + 1] - v[i])
        t = np.asarray(t, dtype=float)
        out = np.interp(t, np.arange(self.values.size) * self.dt, self.values, left=0.0, right=0.0)
        after = t > self.t_end
        if self._hold:
            out = np.where(after, self.values[-1] + self._slope_end * (t - self.t_end), out)
        else:
            out = np.where(after, 0.0, out)
        return out


# -------------------------------------------------------------------- helpers
def _ramps(n: int, n_taper: int, n_end: int | None = None) -> np.ndarray:
    """Weights [n]: half-cosine (Hann) ramps over the first ``n_taper`` and the last ``n_end``
    (default ``n_taper``) samples, 1 between."""
    w = np.ones(n)
    for k, head in ((n_taper, True), (n_taper if n_end is None else n_end, False)):
        if k > 0:
            ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(k) / k))
            if head:
                w[:k] *= ramp
            else:
                w[n - k:] *= ramp[::-1]
    return w


def _cumtrapz(y: np.ndarray, dt: float, axis: int = 0) -> np.ndarray:
    y = np.moveaxis(np.asarray(y, dtype=float), axis, 0)
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * dt * (y[1:] + y[:-1]), axis=0)
    return np.moveaxis(out, 0, axis)


# -------------------------------------------------------------------- readers
def read_motion(path, units: str | None = None) -> GroundMotion:
    """Read a PEER AT2 record or a two-column (time, acceleration) text file.

    ``units``: units of the values in the file ('g', 'm/s2', 'cm/s2'). For AT2 files the header
    says it (an explicit ``units`` that contradicts the header is an error); text files default to
    'g'. The result is in m/s^2. Errors name the file, the line and the problem.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: motion file not found")
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not a text file ({exc.reason} at byte {exc.start})") from None
    lines = text.splitlines()
    if not any(ln.strip() for ln in lines):
        raise ValueError(f"{p}: empty motion file")
    for i, ln in enumerate(lines[:12]):
        if re.search(r"\bNPTS\b", ln, re.I):
            return _read_at2(p, lines, i, units)
    if p.suffix.upper() == ".AT2":
        raise ValueError(f"{p}: PEER AT2 file without an 'NPTS=..., DT=...' or "
                         "'<npts> <dt> NPTS, DT' header line in its first 12 lines")
    return _read_two_column(p, lines, units)


def _number(tok: str, where: str, what: str) -> float:
    try:
        x = float(tok)
    except ValueError:
        raise ValueError(f"{where}: {what} {tok!r} is not a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{where}: {what} {tok!r} is not finite")
    return x


def _read_at2(p: Path, lines: list[str], ih: int, units: str | None) -> GroundMotion:
    where = f"{p}, line {ih + 1}"
    hdr = lines[ih]
    m = _NGA_HEADER.search(hdr) or _OLD_HEADER.match(hdr)
    if m is None:
        raise ValueError(f"{where}: garbled AT2 header {hdr.strip()!r} (expected 'NPTS= n, DT= dt SEC' "
                         "or 'n dt NPTS, DT')")
    npts_f = _number(m.group(1), where, "NPTS")
    if npts_f != int(npts_f) or npts_f < 2:
        raise ValueError(f"{where}: NPTS={m.group(1)} must be an integer >= 2")
    npts = int(npts_f)
    dt = _number(m.group(2), where, "DT")
    if dt <= 0.0:
        raise ValueError(f"{where}: DT={m.group(2)} must be > 0 s")
    head_text = "\n".join(lines[:ih])
    file_units = next((u for rx, u in _AT2_UNITS if rx.search(head_text)), None)
    header_units = file_units is not None
    if units is not None:
        key, _ = _unit_factor(units, str(p))
        if file_units is not None and key != file_units:
            raise ValueError(f"{p}: units={units!r} contradicts the header, which says {file_units!r}")
        file_units = key
    if file_units is None:
        raise ValueError(f"{p}: the AT2 header gives no units (e.g. 'UNITS OF G'); pass units=")
    _, factor = _unit_factor(file_units, str(p))
    values = []
    for j in range(ih + 1, len(lines)):
        for tok in lines[j].split():
            values.append(_number(tok, f"{p}, line {j + 1}", "value"))
    if len(values) != npts:
        raise ValueError(f"{p}: header line {ih + 1} says NPTS={npts} but {len(values)} values follow")
    name = lines[1].strip() if ih >= 2 else p.stem
    meta = {"format": "PEER AT2", "units_in_file": file_units, "header": lines[:ih + 1],
            "t_start_file": 0.0, "units_source": "header" if header_units else "given"}
    return GroundMotion(dt, np.array(values) * factor, name=name, source=str(p), meta=meta)


def _looks_like_npts_dt(rows) -> bool:
    """First row 'NPTS DT' rather than data: integer first value not on the time grid."""
    if len(rows) < 3 or not float(rows[0][0]).is_integer() or rows[0][0] < 1:
        return False
    step = rows[2][0] - rows[1][0]
    return abs((rows[1][0] - rows[0][0]) - step) > 0.01 * abs(step)


def _read_two_column(p: Path, lines: list[str], units: str | None) -> GroundMotion:
    key, factor = _unit_factor("g" if units is None else units, str(p))
    rows, lineno = [], []
    header_dt = None
    title = None
    for j, ln in enumerate(lines):
        s = ln.split("#", 1)[0].strip()
        if not s:
            continue
        toks = s.replace(",", " ").split()
        where = f"{p}, line {j + 1}"
        if not rows and title is None:
            try:
                [float(t) for t in toks]
            except ValueError:
                title = s  # one non-numeric title line
                continue
        if len(toks) != 2:
            raise ValueError(f"{where}: expected 2 columns (time, acceleration), found {len(toks)}: {s!r}")
        t, a = (_number(tok, where, what) for tok, what in zip(toks, ("time", "acceleration")))
        rows.append((t, a))
        lineno.append(j + 1)
    if _looks_like_npts_dt(rows):
        header_npts, header_dt = int(rows[0][0]), rows[0][1]
        where = f"{p}, line {lineno[0]}"
        if header_dt <= 0.0:
            raise ValueError(f"{where}: header DT={header_dt} must be > 0 s")
        rows, lineno = rows[1:], lineno[1:]
        if header_npts != len(rows):
            raise ValueError(f"{where}: header NPTS={header_npts} but {len(rows)} data rows follow")
    if len(rows) < 2:
        raise ValueError(f"{p}: fewer than 2 (time, acceleration) rows")
    data = np.array(rows)
    t, a = data[:, 0], data[:, 1]
    dts = np.diff(t)
    if np.any(dts <= 0.0):
        i = int(np.flatnonzero(dts <= 0.0)[0])
        raise ValueError(f"{p}, line {lineno[i + 1]}: time {t[i + 1]} does not increase "
                         f"(previous {t[i]}); dt <= 0")
    step = float(np.median(dts))
    off = np.abs(dts - step) > 0.01 * step
    if np.any(off):
        i = int(np.flatnonzero(off)[0])
        raise ValueError(f"{p}, line {lineno[i + 1]}: non-uniform time column (step {dts[i]:.6g} s from "
                         f"t={t[i]:.6g} to t={t[i + 1]:.6g} s; the usual step is {step:.6g} s)")
    dt = (t[-1] - t[0]) / (t.size - 1)
    drift = np.abs(t - (t[0] + dt * np.arange(t.size)))
    if np.any(drift > 0.25 * dt):
        i = int(np.flatnonzero(drift > 0.25 * dt)[0])
        raise ValueError(f"{p}, line {lineno[i]}: non-uniform time column (t={t[i]:.6g} s is "
                         f"{drift[i]:.3g} s off a uniform grid of step {dt:.6g} s)")
    if header_dt is not None and abs(header_dt - dt) > 1e-3 * dt:
        raise ValueError(f"{p}: header DT={header_dt} but the time column step is {dt:.6g}")
    if header_dt is not None:
        dt = header_dt
    meta = {"format": "two-column text", "units_in_file": key, "t_start_file": float(t[0]),
            "units_source": "default" if units is None else "given"}
    if title:
        meta["title"] = title
    return GroundMotion(dt, a * factor, name=p.stem, source=str(p), meta=meta)
