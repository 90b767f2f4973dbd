"""The codeless RunnerGeneAPI USD schema, as package data.

schema.usda (source), generatedSchema.usda and plugInfo.json.
"""
