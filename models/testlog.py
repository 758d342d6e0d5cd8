"""Free-running test logs: one CSV format in, one out.

Format (UTF-8 text, comma separated, one header row, one sample a row)::

    # any number of comment lines starting with '#' (test name, ship, date, ...)
    time_s,rudder_deg,heading_deg,yaw_rate_deg_s,u_mps,v_mps,x_m,y_m,propeller_rps
    0.0,0.0,0.0,0.0,0.5,0.0,0.0,0.0,10.75
    0.1,2.6,0.0,0.001,0.5,0.0,0.05,0.0,10.75

* Required columns: ``time_s`` (s, strictly increasing), ``rudder_deg`` (deg, positive to
  starboard, i.e. giving positive yaw rate), ``heading_deg`` (deg, clockwise from north; wrapped
  or not -- it is unwrapped on loading).
* Optional columns: ``yaw_rate_deg_s`` (deg/s), ``u_mps``, ``v_mps`` (m/s, body frame),
  ``x_m``, ``y_m`` (m, north and east), ``propeller_rps`` (rev/s). Column order is free;
  unknown columns are refused (a typo would otherwise silently drop a signal).
* The rudder on a row is held until the next row (zero-order hold), as a logger records it.

Validation (:func:`read_log`) raises ``ValueError`` naming the file, the line number (1-based,
counting the header and comments) and the column: a row with fewer or more fields than the
header (a truncated file), a value that is not a number, NaN or infinite, outside its column's
range (:data:`RANGES`: |rudder| <= 90 deg, |yaw rate| <= 100 deg/s, |u|, |v| <= 50 m/s,
|x|, |y| <= 1e6 m, |heading| <= 1e6 deg, |time| <= 1e7 s, |shaft| <= 1000 rev/s), time not
strictly increasing, a median sampling period below 1 us, or a gap in time larger than
``max_gap_factor`` times the median sampling period.
Inside the program everything is SI and radians (:class:`TestLog`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from shipgnc.core.result import atomic_write_text, read_text_file

REQUIRED = ("time_s", "rudder_deg", "heading_deg")
OPTIONAL = ("yaw_rate_deg_s", "u_mps", "v_mps", "x_m", "y_m", "propeller_rps")
# CSV column -> (TestLog field, factor from file units to SI)
_COLUMNS = {"time_s": ("time_s", 1.0), "rudder_deg": ("rudder_rad", math.pi / 180),
            "heading_deg": ("heading_rad", math.pi / 180),
            "yaw_rate_deg_s": ("yaw_rate_rad_s", math.pi / 180), "u_mps": ("u_mps", 1.0),
            "v_mps": ("v_mps", 1.0), "x_m": ("x_m", 1.0), "y_m": ("y_m", 1.0),
            "propeller_rps": ("propeller_rps", 1.0)}
DEFAULT_MAX_GAP_FACTOR = 5.0
#: documented physical range of each column (file units; ours: beyond any manoeuvring test,
#: tight enough that nothing overflows in a fit), and the shortest sampling period accepted
RANGES = {"time_s": 1e7, "rudder_deg": 90.0, "heading_deg": 1e6, "yaw_rate_deg_s": 100.0, "u_mps": 50.0,
          "v_mps": 50.0, "x_m": 1e6, "y_m": 1e6, "propeller_rps": 1000.0}
MIN_PERIOD_S = 1e-6
#: most data rows a log may have (ours): an hour of 10 Hz records is 36 000; the shooting fit of a
#: 100 000-row log took about 2 minutes and 0.8 GB, 2 million rows filled 23 GB (decimate longer logs)
MAX_LOG_ROWS = 50_000


@dataclass(frozen=True)
class TestLog:
    """A manoeuvring-test record in SI units and radians, time-major 1-D arrays of equal length.

    Parameters
    ----------
    time_s : ndarray
        Sample times (s), strictly increasing.
    rudder_rad : ndarray
        Rudder angle (rad, positive to starboard), held from ``time_s[k]`` to ``time_s[k+1]``.
    heading_rad : ndarray
        Heading psi (rad), unwrapped.
    yaw_rate_rad_s, u_mps, v_mps, x_m, y_m, propeller_rps : ndarray or None
        Optional measured yaw rate (rad/s), surge and sway speed (m/s), position (m) and
        shaft speed (rev/s).
    name : str
        A label (file name or test name).
    """

    __test__ = False  # not a pytest test class despite the name

    time_s: np.ndarray
    rudder_rad: np.ndarray
    heading_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray | None = None
    u_mps: np.ndarray | None = None
    v_mps: np.ndarray | None = None
    x_m: np.ndarray | None = None
    y_m: np.ndarray | None = None
    propeller_rps: np.ndarray | None = None
    name: str = "log"

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"TestLog.{f.name} must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"TestLog.{f.name} has {arr.size} samples, time_s has {n}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"TestLog.{f.name} has non-finite values at sample "
                                 f"{int(np.flatnonzero(~np.isfinite(arr))[0])}")
            object.__setattr__(self, f.name, arr)
        if n is None or n < 3:
            raise ValueError("TestLog.time_s needs at least 3 samples")
        bad = np.flatnonzero(np.diff(self.time_s) <= 0)
        if bad.size:
            raise ValueError(f"TestLog.time_s must be strictly increasing (sample {int(bad[0]) + 1})")

    @property
    def n(self) -> int:
        return int(self.time_s.size)

    def columns(self) -> tuple[str, ...]:
        """CSV columns this log has (required first)."""
        return REQUIRED + tuple(c for c in OPTIONAL if getattr(self, _COLUMNS[c][0]) is not None)

    def to_csv_text(self, comment: str = "") -> str:
        """The log in the CSV format of the module docstring."""
        cols = self.columns()
        data = np.column_stack([getattr(self, _COLUMNS[c][0]) / _COLUMNS[c][1] for c in cols])
        lines = [f"# {line}" for line in comment.splitlines()] if comment else []
        lines.append(",".join(cols))
        lines += [",".join(f"{v:.10g}" for v in row) for row in data]
        return "\n".join(lines) + "\n"


def log_from_result(result, heading_noise_rad: float = 0.0, rate_noise_rad_s: float = 0.0,
                    velocity_noise_mps: float = 0.0, seed: int | None = 0,
                    include_optional: bool = True, name: str = "log") -> TestLog:
    """A simulated run (a :class:`~shipgnc.core.result.Result`) as a measured log.

    The rudder on row k is the mean rudder angle over [t_k, t_k+1] (trapezoid of the servo
    state, exact on its rate-limited ramps), as a logger that averages over its sampling
    interval records it; held by zero-order hold it gives the right rudder integral. Logging
    the instantaneous angle instead delays the rudder by half a sample and biases a Nomoto fit
    by a few per cent (see docs/IDENTIFICATION.md).

    Parameters
    ----------
    result : Result
        The run (a manoeuvre of :mod:`shipgnc.controllers.manoeuvres`, or any closed loop).
    heading_noise_rad, rate_noise_rad_s, velocity_noise_mps : float
        Standard deviations of white Gaussian measurement noise added to heading (rad),
        yaw rate (rad/s) and u, v (m/s).
    seed : int or None
        Seed of the numpy Generator for the noise.
    include_optional : bool
        Also write yaw rate, u, v, position and shaft speed columns.
    name : str
        Label of the log.
    """
    for key, value in (("heading_noise_rad", heading_noise_rad), ("rate_noise_rad_s", rate_noise_rad_s),
                       ("velocity_noise_mps", velocity_noise_mps)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{key} must be finite and >= 0, got {value!r}")
    rng = np.random.default_rng(seed)
    obs = result.observed
    n = result.time.size
    psi = obs["psi"] + heading_noise_rad * rng.standard_normal(n)
    extra = {}
    if include_optional:
        extra = {"yaw_rate_rad_s": obs["r"] + rate_noise_rad_s * rng.standard_normal(n),
                 "u_mps": obs["u"] + velocity_noise_mps * rng.standard_normal(n),
                 "v_mps": obs["v"] + velocity_noise_mps * rng.standard_normal(n),
                 "x_m": obs["x"].copy(), "y_m": obs["y"].copy(), "propeller_rps": obs["n"].copy()}
    rudder = obs["delta"].copy()
    rudder[:-1] = 0.5 * (obs["delta"][:-1] + obs["delta"][1:])
    return TestLog(time_s=result.time.copy(), rudder_rad=rudder, heading_rad=psi, name=name, **extra)


def write_log(path: str | Path, log: TestLog, comment: str = "") -> Path:
    """Write ``log`` to ``path`` atomically (temporary file + rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, log.to_csv_text(comment))
    return path


def read_log(path: str | Path, max_gap_factor: float = DEFAULT_MAX_GAP_FACTOR) -> TestLog:
    """Load and validate a CSV log (see the module docstring); raises ``ValueError``."""
    text = read_text_file(path, "log file")
    return parse_log(text, name=str(path), max_gap_factor=max_gap_factor)


def parse_log(text: str, name: str = "<log>", max_gap_factor: float = DEFAULT_MAX_GAP_FACTOR) -> TestLog:
    """Parse the text of a CSV log; ``name`` is used in error messages."""
    if not (math.isfinite(max_gap_factor) and max_gap_factor > 1.0):
        raise ValueError(f"max_gap_factor must be finite and > 1, got {max_gap_factor!r}")
    header, header_line, rows, line_numbers = None, 0, [], []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.split(",")]
        if header is None:
            header, header_line = parts, lineno
            _check_header(header, name, lineno)
            continue
        if len(parts) != len(header):
            raise ValueError(f"{name}: line {lineno}: {len(parts)} field(s), the header (line "
                             f"{header_line}) has {len(header)}: truncated or malformed row")
        values = []
        for col, p in zip(header, parts):
            try:
                v = float(p)
            except ValueError:
                raise ValueError(f"{name}: line {lineno}: column {col}: {p!r} is not a number") from None
            if not math.isfinite(v):
                raise ValueError(f"{name}: line {lineno}: column {col}: {p!r} is not finite (NaN/inf row)")
            if abs(v) > RANGES[col]:
                raise ValueError(f"{name}: line {lineno}: column {col}: {p!r} out of range "
                                 f"[-{RANGES[col]:g}, {RANGES[col]:g}]")
            values.append(v)
        rows.append(values)
        line_numbers.append(lineno)
        if len(rows) > MAX_LOG_ROWS:
            raise ValueError(f"{name}: line {lineno}: more than {MAX_LOG_ROWS} data rows; at most {MAX_LOG_ROWS} "
                             "(decimate the log, e.g. to 10 Hz)")
    if header is None:
        raise ValueError(f"{name}: no header row; required columns: {', '.join(REQUIRED)}")
    if len(rows) < 3:
        raise ValueError(f"{name}: {len(rows)} data row(s); at least 3 are needed")
    data = np.array(rows)
    t = data[:, header.index("time_s")]
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise ValueError(f"{name}: line {line_numbers[k]}: column time_s: {t[k]:g} s is not after "
                         f"{t[k - 1]:g} s on line {line_numbers[k - 1]} (time must increase strictly)")
    med = float(np.median(dt))
    if med < MIN_PERIOD_S:
        raise ValueError(f"{name}: column time_s: median sampling period {med:g} s; at least {MIN_PERIOD_S:g} s")
    gaps = np.flatnonzero(dt > max_gap_factor * med)
    if gaps.size:
        k = int(gaps[0]) + 1
        raise ValueError(f"{name}: line {line_numbers[k]}: column time_s: gap of {dt[k - 1]:g} s after "
                         f"line {line_numbers[k - 1]} ({dt[k - 1] / med:.1f} x the median period "
                         f"{med:g} s; limit {max_gap_factor:g} x)")
    kwargs = {}
    for j, col in enumerate(header):
        field_name, factor = _COLUMNS[col]
        kwargs[field_name] = data[:, j] * factor
    kwargs["heading_rad"] = np.unwrap(kwargs["heading_rad"])
    return TestLog(name=name, **kwargs)


def _check_header(header: list[str], name: str, lineno: int) -> None:
    unknown = [c for c in header if c not in _COLUMNS]
    if unknown:
        raise ValueError(f"{name}: line {lineno}: unknown column(s) {unknown}; allowed: "
                         f"{', '.join(REQUIRED + OPTIONAL)}")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"{name}: line {lineno}: duplicate column(s) {dup}")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ValueError(f"{name}: line {lineno}: missing required column(s) {missing}; "
                         f"required: {', '.join(REQUIRED)}")
