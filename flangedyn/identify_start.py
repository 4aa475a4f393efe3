"""Physically based starting values for `flangedyn.identify`: read from the record
itself, before any simulation.

* the dominant frequency of the record's spectrum → a stiffness through the zone-mode
  formulas (transverse mode ``ω² = 2kL²/J``, axial ``ω² = 2k/m``; a bilinear joint
  swinging through zones II and IV has one spring on each stiffness, so its
  transverse stiffness ``L²(a + b)`` is that of ``k = (a + b)/2``, model.md §4);
* the damping ratio from the decay of the peaks (`flangedyn.measured`);
* the impact instant from the onset of the motion;
* the size of the springs' deformation (the scale of the nonlinear coefficients).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .analysis import dominant_frequency
from .measured import estimate_damping_ratio
from .record import Record, channel_position

#: fraction of the peak the onset detector waits for (well above a few % noise)
ONSET_LEVEL = 0.25


@dataclass(frozen=True)
class Start:
    """What the record says before any simulation.

    ``frequency_hz`` (dominant), ``transverse`` (whether it is read as the θ mode),
    ``stiffness`` [N/m] (effective, from the zone-mode formula), ``zeta`` (from the
    decay, or a default), ``t0`` [s] (onset of the motion), ``delta_scale`` [m]
    (size of the spring deformations).
    """

    frequency_hz: float
    transverse: bool
    stiffness: float
    zeta: float
    t0: float
    delta_scale: float
    notes: tuple = ()


def _main_channel(record: Record) -> str:
    """The channel read for the spectrum and the decay: the first one that carries the
    transverse motion (θ, a spring, an off-centre accelerometer), else the first."""
    for name in record.names:
        x = channel_position(name)
        if name != "u" and (x is None or x != 0.0):
            return name
    return record.names[0]


def read_start(record: Record, m: float, J: float, L: float, k_given: float, *,
               decay: bool = True) -> Start:
    """Starting values from the record (no simulation). A record too short for its
    spectrum (fewer than two periods) starts from the given stiffness ``k_given``
    [N/m] instead, with a note saying so; ``decay``: whether the damping is wanted
    (else no note about it)."""
    name = _main_channel(record)
    t, y = record.t, record.channels[name]
    peak = dominant_frequency(t, y)
    transverse = name != "u" and channel_position(name) != 0.0
    notes = []
    if peak.frequency_hz is None:
        k = k_given
        w = math.sqrt(2 * k * L * L / J) if transverse else math.sqrt(2 * k / m)
        f = w / (2 * math.pi)
        notes.append(f"no frequency read from {name} ({peak.reason}): the stiffness "
                     f"starts from the given {k:.4g} N/m")
    else:
        f = float(peak.frequency_hz)
        w = 2 * math.pi * f
        k = w * w * J / (2 * L * L) if transverse else w * w * m / 2
    # onset: the motion after an impact at t0 grows like sin(ω(t − t0))
    level = ONSET_LEVEL * np.max(np.abs(y - np.median(y[: max(len(y) // 50, 2)])))
    first = int(np.argmax(np.abs(y) >= level))
    t0 = max(float(t[first]) - math.asin(ONSET_LEVEL) / w, float(t[0]))
    after = t >= t0
    dec = estimate_damping_ratio(t[after], y[after])
    zeta = dec["zeta"]
    if zeta is None or not (0 <= zeta < 0.5):
        if decay:
            notes.append(f"no decay read from {name} ({dec['reason'] or 'out of range'}):"
                         " the damping starts at ζ = 1 %")
        zeta = 0.01
    amp = float(np.max(np.abs(y)))
    x = channel_position(name)
    if name in ("delta1", "delta2", "u"):
        scale = amp
    elif name == "theta":
        scale = L * amp
    elif name == "theta_ddot":
        scale = L * amp / (w * w)
    else:   # accelerometer: |x θ̈| ≈ |x| ω² θ, the springs move by L θ
        scale = L * amp / (w * w * max(abs(x), 1e-9 * L)) if x else amp / (w * w)
    return Start(f, transverse, k, float(zeta), t0, max(scale, 1e-300), tuple(notes))


def bilinear_pair(k: float, ratio: float) -> tuple[float, float]:
    """Tension and compression stiffnesses (a, b = ratio·a) with the transverse
    stiffness of zones II and IV of an effective stiffness k: ``a + b = 2k``."""
    a = 2 * k / (1 + ratio)
    return a, ratio * a
