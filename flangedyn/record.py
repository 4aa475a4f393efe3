"""A measured impact response with several channels, and the model's counterpart.

A `Record` holds instants ``t`` [s] and one or more channels, each named by what it
measures (SI units):

==============  ===============================================================
``u``           axial displacement of the centre O [m]
``theta``       rotation [rad]
``delta1``      deformation of spring 1, ``u + Lθ`` [m] (positive = tension)
``delta2``      deformation of spring 2, ``u − Lθ`` [m]
``accel@x``     acceleration along the axis at distance ``x`` [m] from the centre,
                ``ü + x·θ̈`` [m/s²] (an accelerometer; several allowed)
``theta_ddot``  angular acceleration θ̈ [rad/s²] (`flangedyn.measured`'s records)
==============  ===============================================================

The CSV form has the header ``t`` and channel names, e.g. ``t,theta,accel@1.2``
(`parse_record_csv`); refusals are one line naming the problem, as for
`flangedyn.measured` and `flangedyn.fit`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .limits import MAX_BYTES, MAX_ROWS
from .measured import _quote, csv_rows

#: channel name -> unit (``accel@x`` is the pattern for the accelerometers)
CHANNELS = {"u": "m", "theta": "rad", "delta1": "m", "delta2": "m", "accel@x": "m/s²",
            "theta_ddot": "rad/s²"}
#: fewest samples a record needs (a spectrum and a decay to read)
MIN_SAMPLES = 16


def channel_position(name: str) -> float | None:
    """The distance x [m] of an ``accel@x`` channel, None for the other channels;
    ValueError for a name that is not a channel."""
    if name in CHANNELS and name != "accel@x":
        return None
    if name.startswith("accel@"):
        try:
            x = float(name[len("accel@"):])
        except ValueError:
            x = math.nan
        if math.isfinite(x):
            return x
        raise ValueError(f"channel {name!r}: accel@x needs a distance x in m, e.g. accel@1.2")
    raise ValueError(f"column {name!r} is not a channel: expected u, theta, delta1, delta2, "
                     "theta_ddot or accel@x (x the distance from the centre in m)")


def channel_unit(name: str) -> str:
    return "m/s²" if channel_position(name) is not None else CHANNELS[name]


def from_measured(quantity: str, t, values) -> Record:
    """A `Record` of one `flangedyn.measured` record (``u``, ``theta``, ``u_ddot`` =
    the acceleration at the centre, ``accel@0``, or ``theta_ddot``)."""
    name = {"u_ddot": "accel@0"}.get(quantity, quantity)
    return Record(t, {name: values})


@dataclass(frozen=True)
class Record:
    """Instants ``t`` [s], shape (n,), and ``channels``: name -> values, shape (n,).

    Validated at construction (ValueError naming the problem): at least
    `MIN_SAMPLES` instants, strictly increasing and finite; every channel named
    (see the module docstring), finite, of the same length, and not constant.
    """

    t: np.ndarray
    channels: dict

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"t must be one-dimensional, got shape {t.shape}")
        if t.size < MIN_SAMPLES:
            raise ValueError(f"too short: at least {MIN_SAMPLES} samples needed, got {t.size}")
        if t.size > MAX_ROWS:
            raise ValueError(f"at most {MAX_ROWS} samples, got {t.size}")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"t: not a finite number at sample {_first_bad(t) + 1}")
        if np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0))
            raise ValueError(f"times must increase strictly: sample {i + 2} "
                             f"(t = {t[i + 1]:g} s) is not after {t[i]:g} s")
        if not self.channels:
            raise ValueError("a record needs at least one channel")
        chans = {}
        for name, v in self.channels.items():
            channel_position(name)
            v = np.asarray(v, dtype=float)
            if v.shape != t.shape:
                raise ValueError(f"channel {name}: {v.size} values for {t.size} instants")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"channel {name}: not a finite number at sample "
                                 f"{_first_bad(v) + 1}")
            if np.ptp(v) == 0:
                raise ValueError(f"channel {name} is constant ({v[0]:g} "
                                 f"{channel_unit(name)}): nothing to fit")
            chans[name] = v
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "channels", chans)

    @property
    def names(self) -> list[str]:
        return list(self.channels)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def _first_bad(v: np.ndarray) -> int:
    return int(np.argmax(~np.isfinite(v)))


def model_channel(result, name: str) -> np.ndarray:
    """The simulated counterpart of channel ``name`` at ``result.t``.

    Accelerations from the equations of motion of `flangedyn.System`, with each
    spring's force and its damper's: ``m ü = −(f1 + f2)``, ``J θ̈ = −L (f1 − f2)``,
    ``fi = f(δi) + c δ̇i``; ``accel@x = ü + x θ̈``.
    """
    x = channel_position(name)
    if x is None and name != "theta_ddot":
        return np.asarray(getattr(result, name), dtype=float)
    s = result.system
    f1 = s.force(result.delta1) + s.damping * result.delta_dot1
    f2 = s.force(result.delta2) + s.damping * result.delta_dot2
    if x is None:
        return -s.L * (f1 - f2) / s.J
    return -(f1 + f2) / s.m - x * s.L * (f1 - f2) / s.J


def parse_record_csv(text: str | bytes) -> Record:
    """A `Record` from the text (or bytes, e.g. an upload) of a CSV whose header is
    ``t`` and channel names; ValueError naming the line, or the problem with the
    whole file, never quoting more than a short piece of it."""
    rows = csv_rows(text, "t,<channel>,...")
    head = [c.strip() for c in rows[0]]
    if head[0] != "t" or len(head) < 2:
        raise ValueError(f"header must be t and one or more channels (u, theta, delta1, "
                         f"delta2, accel@x, theta_ddot), got {_quote(head)}")
    for i, name in enumerate(head[1:], start=2):
        if not name:
            raise ValueError(f"column {i} has no name: expected u, theta, delta1, delta2 "
                             "or accel@x")
        channel_position(name)
    if len(set(head)) != len(head):
        raise ValueError(f"a column is named twice in the header {_quote(head)}")
    body = rows[1:]
    if len(body) > MAX_ROWS:
        raise ValueError(f"at most {MAX_ROWS} data rows, got {len(body)}")
    data = np.empty((len(body), len(head)))
    for i, r in enumerate(body, start=2):
        if len(r) != len(head):
            raise ValueError(f"line {i}: expected {len(head)} numbers, got {_quote(r)}")
        try:
            data[i - 2] = [float(c) for c in r]
        except ValueError:
            raise ValueError(f"line {i}: not a number: {_quote(r)}") from None
        if not np.all(np.isfinite(data[i - 2])):
            raise ValueError(f"line {i}: not a finite number: {_quote(r)}")
    if len(body) >= 2 and np.any(np.diff(data[:, 0]) <= 0):
        i = int(np.argmax(np.diff(data[:, 0]) <= 0)) + 3
        raise ValueError(f"line {i}: times must increase strictly")
    return Record(data[:, 0], {name: data[:, j] for j, name in enumerate(head) if j})


def read_record_csv(path) -> Record:
    """Read a record CSV file (see `parse_record_csv`); ValueError on anything
    unusable, the size checked before parsing."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as e:
        raise ValueError(f"cannot read {path}: {e.strerror}") from None
    return parse_record_csv(data)


def write_record_csv(path, t, channels: dict) -> None:
    """Write ``t`` and ``channels`` (name -> values) as a record CSV."""
    names = list(channels)
    cols = np.column_stack([np.asarray(t, float)] + [np.asarray(channels[n], float)
                                                     for n in names])
    with open(path, "w", newline="") as fh:
        fh.write(",".join(["t", *names]) + "\n")
        np.savetxt(fh, cols, delimiter=",", fmt="%.10g")
