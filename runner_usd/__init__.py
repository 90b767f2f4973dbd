"""runner_usd: human running animation with no motion capture, delivered as UsdSkel.

The data flows one way::

    genes -> model (hopper + balance) -> Motion -> fitness -> evolve
    gene + Motion -> usd (files) -> review (renders read the files)

See README.md for the commands.
"""

__version__ = "0.1.0"
from . import usd as _usd  # noqa: E402,F401  registers RunnerGeneAPI before any stage is opened
