"""USD delivery: the RunnerGeneAPI schema, UsdSkel animations, gene assets, looping clips.

Importing this package registers the codeless RunnerGeneAPI schema plugin (``schemas/``) with
usd-core, before any stage of ours is opened (the review code imports it before it reads a file).
Nothing here knows about rendering; the model knows nothing of this package.
"""

from . import schema

schema.register()
