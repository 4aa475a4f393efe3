"""How long a computed motion stays predictable, and what kind of motion it is
(docs/model.md §9-10).

The solvers are exact to round-off (closed form, exact modal propagation) or to a
stated tolerance (DOP853) *for each finite time*. That does not make the motion
predictable for all time: a bilinear system with a large stiffness ratio is
chaotic, and two initial states a round-off apart part company exponentially.
This package measures that by running the motion twice, a tiny distance apart.

`separation` returns the whole separation curve; `predictability_horizon` reads
the first time it reaches a stated fraction of the motion's amplitude.
`lyapunov` renormalises the separation every few periods (Benettin) to get the
largest Lyapunov exponent. `poincare` returns the state at every upward crossing
of a section (δ2 = 0 by default), and `classify` reads periodic, quasi-periodic
or chaotic off the section and the exponent. `backbone` follows the dominant
frequencies of u and θ as the impact θ̇0 (the energy) grows.

One module a topic: `predictability` (separation, horizon), `sections` (Poincaré),
`exponents` (Lyapunov), `classification`, `backbones`; and what is read off one
run, which `flangedyn.analysis` re-exports: `modes` (zone modes), `spectral`
(dominant frequency and spectrum of samples: a leaf), `frequencies` (of a run,
re-sampled when its output is too coarse). This ``__init__`` only re-exports.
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
