"""USD delivery: the RunnerGeneAPI schema, UsdSkel animations, gene assets, looping clips.

Importing this package registers the codeless RunnerGeneAPI schema plugin (``schemas/``) with
usd-core; ``runner_usd`` imports it first thing so that registration precedes any stage.
Nothing here knows about rendering; the model knows nothing of this package.
"""

from . import schema

schema.register()
