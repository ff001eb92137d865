# cko main workflow.  The full catalog pipeline (solve -> check -> fabricate)
# comes with the workflow issue; this file already runs the unit analyses of
# the paper's figures 3 and 5 and draws figures 4-7.
configfile: "config/config.yaml"


include: "workflow/rules/units.smk"


rule all:
    input:
        expand("outputs/units/{unit}.json", unit=config["units"]),
        "outputs/figures/done.txt",
