# cko main workflow configuration (validated by workflow/schemas/config.schema.yaml).

# One catalog or a list of catalogs (paths relative to the working directory).
# Another catalog: snakemake --cores 2 --config catalog=path/to/catalog.yaml
catalog: config/catalogs/paper.yaml

# Fabrication defaults under every catalog's own `defaults:` (any key of a
# spec's `fabrication:` block; see README, "Fabrication").
fabrication:
  crease: line

# Draw the figures 4-7 of the paper into outputs/figures.
figures: true

# Simulate every design in the nodal bar-and-hinge model (cko simulate: stability in the full
# model, the compression path, barriers, "bistable up to K"): outputs/<design>/simulation.json.
# Opt-in: about 1 s per one-layer design and 3-10 s per multilayer one on this machine.
simulate: false

# Entries per job: each job solves and fabricates about this many entries in one Python process (at
# least min_batches jobs, so small catalogs still use every core).  An entry is rebuilt only when its
# spec, cko or a library changed; rebuild: true builds every entry of every batch that runs.
batch_size: 50
min_batches: 4
rebuild: false
