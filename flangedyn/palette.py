"""The one palette: Okabe–Ito, colour-blind safe, and the colours given to the
model's zones and to the curves of a plot. The dashboard (app/plotting.py) and the
article's figures draw with these.
"""

from __future__ import annotations

#: Okabe–Ito: the colour-blind-safe palette, and the only colours the figures use
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "purple": "#CC79A7"}
_C = OKABE_ITO
#: zone I, II, III, IV (`flangedyn.system.ZONE_NAMES`)
ZONE_COLORS = {1: _C["blue"], 2: _C["orange"], 3: _C["green"], 4: _C["purple"]}
#: the curves of one plot, in order (u, θ; a study's f_u, f_θ; δ1, δ2 take the last two)
FIRST, SECOND, THIRD = _C["black"], _C["vermillion"], _C["blue"]
