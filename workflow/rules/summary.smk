# One summary of the whole catalog.


rule summarize:
    input:
        designs=expand("outputs/{design}/fabrication.json", design=DESIGNS),
        units=expand("outputs/{unit}/analysis.json", unit=UNITS),
        simulations=expand("outputs/{design}/simulation.json", design=DESIGNS) if config["simulate"] else [],
    output:
        csv=report("outputs/summary.csv", category="Summary"),
        html="outputs/summary.html",
    log:
        "outputs/logs/summarize.log",
    benchmark:
        "outputs/benchmarks/summarize.tsv"
    params:
        names=list(ENTRIES),
    resources:
        runtime=5,
        mem_mb=1000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/summarize.py"
