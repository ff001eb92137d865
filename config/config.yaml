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
