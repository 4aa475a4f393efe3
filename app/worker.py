"""What every study worker starts with. The fork server the study pools start their
workers from (flangedyn/executor.py, for sweeps and diagrams: not forked from the server,
whose listening socket a forked worker would keep) imports this module once, at the
server's start (app/warm.py): each worker forked from it has the worker code
imported and the kernels compiled, as a worker forked from the server had."""

import flangedyn
from flangedyn import bifurcation  # noqa: F401  (a diagram's chunks)
from flangedyn import sweep  # noqa: F401  (a sweep's chunks)

flangedyn.warmup()
