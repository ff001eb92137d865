# Units of section 2: stable states, classification, barrier and energy landscape.


rule analyze_unit:
    output:
        analysis="outputs/{unit}/analysis.json",
        landscape=report("outputs/{unit}/landscape.png", category="Units", labels={"unit": "{unit}"}),
    log:
        "outputs/logs/analyze_unit/{unit}.log",
    benchmark:
        "outputs/benchmarks/analyze_unit/{unit}.tsv"
    params:
        spec=lambda wildcards: ENTRIES[wildcards.unit],
    resources:
        runtime=10,
        mem_mb=2000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/analyze_unit.py"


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
