"""How long a computed motion stays predictable, and what kind of motion it is
(docs/model.md §9-10). One module a topic; this ``__init__`` only re-exports.

- `predictability`: `separation` runs the motion twice, a tiny distance apart, and
  returns the separation curve; `predictability_horizon` reads the first time it
  reaches a stated fraction of the motion's amplitude (a bilinear system with a
  large stiffness ratio is chaotic: exact solvers do not make it predictable).
- `exponents`: `lyapunov` renormalises the separation every few periods
  (Benettin) to get the largest Lyapunov exponent.
- `sections`: `poincare` returns the state at every upward crossing of a section
  (δ2 = 0 by default).
- `classification`: `classify` reads periodic, quasi-periodic or chaotic off the
  section and the exponent.
- `backbones`: `backbone` follows the dominant frequencies of u and θ as the
  impact θ̇0 (the energy) grows.

What is read off one run lives here too, and `flangedyn.analysis` re-exports it:
`modes` (zone modes), `spectral` (dominant frequency and spectrum of samples: a
leaf over the model) and `frequencies` (of a run, re-sampled when its output is
too coarse for its motion).
"""

from __future__ import annotations

from .predictability import (
    DEFAULT_REL_PERTURBATION, DEFAULT_THRESHOLD, GENERIC_DIRECTION, Separation,
    predictability_horizon, separation)
from .sections import (
    DISTINCT_RTOL, MAX_SECTION_POINTS, MIN_RETURNS, PERIODIC_MAX_POINTS,
    PoincareSection, SECTIONS, poincare, poincare_cost)
from .exponents import (
    DEFAULT_LYAPUNOV_PERTURBATION, Lyapunov, MAX_SEGMENTS, TAU_PERIODS, lyapunov,
    lyapunov_cost, regular_bound)
from .classification import CLASSES, Classification, classify, needs_lyapunov
from .backbones import BACKBONE_T_END, Backbone, MAX_BACKBONE, backbone, backbone_cost

__all__ = [
    "DEFAULT_REL_PERTURBATION", "DEFAULT_THRESHOLD", "GENERIC_DIRECTION", "Separation",
    "separation", "predictability_horizon", "SECTIONS", "DISTINCT_RTOL", "MIN_RETURNS",
    "PERIODIC_MAX_POINTS", "MAX_SECTION_POINTS", "PoincareSection", "poincare",
    "poincare_cost", "DEFAULT_LYAPUNOV_PERTURBATION", "TAU_PERIODS", "MAX_SEGMENTS",
    "Lyapunov", "regular_bound", "lyapunov", "lyapunov_cost", "CLASSES",
    "Classification", "needs_lyapunov", "classify", "BACKBONE_T_END", "MAX_BACKBONE",
    "Backbone", "backbone", "backbone_cost",
]
