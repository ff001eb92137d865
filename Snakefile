# cko main workflow: for every entry of the design catalog(s), solve -> check ->
# fabricate (DXF, FOLD, STL where a solid is wanted, previews), analyse the
# units, and write one summary of the batch (outputs/summary.csv, .html).
#
#   snakemake --cores 2                                   # the paper's catalog
#   snakemake --cores 2 --config catalog=my/catalog.yaml  # another catalog
#   snakemake --report outputs/report.html                # after a run
#   snakemake --workflow-profile workflow/profiles/slurm  # on a SLURM cluster


configfile: "config/config.yaml"


FIGURES = ["figure4_phase_diagram", "figure5_energy_landscape", "figure6_tension_curves", "figure7_barrier_map"]


include: "workflow/rules/common.smk"
include: "workflow/rules/units.smk"
include: "workflow/rules/designs.smk"
include: "workflow/rules/summary.smk"


rule all:
    input:
        "outputs/summary.csv",
        "outputs/summary.html",
        expand("outputs/figures/{figure}.png", figure=FIGURES) if config["figures"] else [],
    default_target: True
