"""Plausible ranges and work budgets, in one place.

Every loop a user can start has a limit and says which knob raises it
(diffrax's ``max_steps`` is the model): the solvers stop with status "failed" and a
message naming the keyword, never run for ever.
"""

from __future__ import annotations

#: output instants of one run (`simulate(n_points=...)`)
MAX_POINTS = 10_000_000
#: DOP853 steps of one run (`simulate(max_steps=...)`); no article case needs 1e6
MAX_STEPS = 20_000_000
#: zone switches of one run (`simulate(max_switches=...)`); no article case needs 1e5
MAX_SWITCHES = 10_000_000
#: data rows of an uploaded or read CSV (fit, measured response)
MAX_ROWS = 100_000
