# The paper's figures 4-7 (the units of section 2 are analysed in the batches of designs.smk).


rule draw_figures:
    output:
        report(
            expand("outputs/figures/{figure}.png", figure=FIGURES),
            category="Paper figures",
        ),
    log:
        "outputs/logs/draw_figures.log",
    benchmark:
        "outputs/benchmarks/draw_figures.tsv"
    resources:
        runtime=20,
        mem_mb=4000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/draw_figures.py"
