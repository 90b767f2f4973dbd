"""The codeless RunnerGeneAPI USD schema (a data package: schema.usda, generatedSchema.usda, plugInfo.json)."""
