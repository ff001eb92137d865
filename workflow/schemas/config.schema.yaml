$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the cko main workflow (config/config.yaml).
type: object
additionalProperties: false
properties:
  catalog:
    description: >
      a catalog file, or a list of them (paths relative to the working
      directory); loaded by cko.pipeline.catalog.load_catalogs
    oneOf:
      - {type: string, minLength: 1, maxLength: 4096}
      - {type: array, items: {type: string, minLength: 1, maxLength: 4096}, minItems: 1, maxItems: 1000}
  fabrication:
    description: >
      fabrication defaults under every catalog's own (keys of a spec's
      fabrication block, checked per design by the design schema)
    type: object
    default: {}
  figures:
    description: draw the figures 4-7 of the paper into outputs/figures
    type: boolean
    default: true
  simulate:
    description: >
      simulate every design in the nodal bar-and-hinge model (outputs/<design>/simulation.json;
      summary columns stable_full_model, collapse_as_designed, robust_up_to_k)
    type: boolean
    default: false
  batch_size:
    description: catalog entries per job (about; the entries of a batch are built in one process)
    type: integer
    minimum: 1
    maximum: 100000
    default: 50
  min_batches:
    description: at least this many batches (jobs), so that a small catalog still uses every core
    type: integer
    minimum: 1
    maximum: 100000
    default: 4
  rebuild:
    description: build every entry of a batch that runs, even when its stored key says it is current
    type: boolean
    default: false
required: [catalog]
