"""runner_usd: human running animation with no motion capture, delivered as UsdSkel.

The data flows one way::

    genes -> model (hopper + balance) -> Motion -> fitness -> evolve
    gene + Motion -> usd (files) -> review (renders read the files)

See README.md for the commands.
"""

__version__ = "0.1.0"
# Nothing is imported here: ``import runner_usd.model`` loads numpy only. ``runner_usd.usd``
# registers the RunnerGeneAPI schema when it is imported, before it opens any stage; the review
# code imports it before it opens one.
