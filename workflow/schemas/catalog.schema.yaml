$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  A cko design catalog. Each entry of `designs` is a design spec without its
  `name` (the key is the name), validated after merging `defaults` against the
  design schema that `cko design` uses (cko/schemas/design.schema.json).
  This file documents the format; the workflow loads catalogs with
  cko.pipeline.catalog.load_catalogs (workflow/rules/common.smk), which enforces it and
  more: a file of at most 8 MiB of UTF-8, YAML without aliases or duplicate
  keys, reserved names refused in any case, no two names differing only in
  case, a relative surface.profile resolved against the catalog's folder.
type: object
additionalProperties: false
properties:
  defaults:
    type: object
    description: merged under every entry (nested mappings key by key; the entry wins); no `name`
    not: {required: [name]}
  designs:
    type: object
    minProperties: 1
    propertyNames:
      description: >
        A design name is a folder name (outputs/NAME/): 1 to 100 ASCII letters,
        digits, '_', '.', '-', starting with a letter or digit; the (?!\n)
        lookahead makes Python's re ($ also matches before a final newline)
        agree with ECMA. The workflow's own entries of outputs/ are reserved.
      maxLength: 100
      pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}(?!\\n)$"
      not: {enum: [logs, benchmarks, figures, summary.csv, summary.html, report.html]}
    additionalProperties: {type: object}
required: [designs]
