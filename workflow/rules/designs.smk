# Per design: solve (with its checks) -> fabricate.


rule solve_design:
    output:
        "outputs/{design}/design.json",
    log:
        "outputs/logs/solve_design/{design}.log",
    benchmark:
        "outputs/benchmarks/solve_design/{design}.tsv"
    params:
        spec=lambda wildcards: ENTRIES[wildcards.design],
    resources:
        runtime=10,
        mem_mb=2000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/solve_design.py"


rule fabricate_design:
    input:
        "outputs/{design}/design.json",
    output:
        record="outputs/{design}/fabrication.json",
        pattern=report("outputs/{design}/pattern.png", category="Crease patterns", labels={"design": "{design}"}),
        model=report("outputs/{design}/model.png", category="Models", labels={"design": "{design}"}),
    log:
        "outputs/logs/fabricate_design/{design}.log",
    benchmark:
        "outputs/benchmarks/fabricate_design/{design}.tsv"
    resources:
        runtime=30,
        mem_mb=4000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/fabricate_design.py"


# Opt-in (config simulate: true): the nodal bar-and-hinge simulation of every design, after its
# fabrication (one writer per directory at a time), never stopping the batch.
rule simulate_design:
    input:
        design="outputs/{design}/design.json",
        fabricated="outputs/{design}/fabrication.json",
    output:
        record="outputs/{design}/simulation.json",
        plot=report("outputs/{design}/compression.png", category="Simulations",
                    labels={"design": "{design}", "figure": "energy and force"}),
        animation=report("outputs/{design}/compression.gif", category="Simulations",
                         labels={"design": "{design}", "figure": "animation"}),
    log:
        "outputs/logs/simulate_design/{design}.log",
    benchmark:
        "outputs/benchmarks/simulate_design/{design}.tsv"
    resources:
        runtime=30,
        mem_mb=4000,
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/simulate_design.py"
