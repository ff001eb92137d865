$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  A cko design catalog. Each entry of `designs` is a design spec without its
  `name` (the key is the name), validated after merging `defaults` against the
  design schema that `cko design` uses (cko/schemas/design.schema.json).
type: object
additionalProperties: false
properties:
  defaults:
    type: object
    description: merged under every entry (nested mappings key by key; the entry wins)
  designs:
    type: object
    minProperties: 1
    propertyNames:
      pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"
      not: {enum: [logs, benchmarks, figures, summary.csv, summary.html, report.html]}
    additionalProperties: {type: object}
required: [designs]
