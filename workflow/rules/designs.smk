# Catalog entries in batches: one job solves and fabricates (a unit: analyses) many entries in one
# Python process, and rebuilds only the entries whose spec, cko or libraries changed since their
# outputs were made (cko.pipeline.jobs); the others cost a file read.  An entry's batch depends only
# on its name and the number of batches, so editing one entry reruns one batch.


for k, names in enumerate(BATCHES):

    rule:
        name:
            f"build_batch_{k}"
        output:
            **batch_outputs(names),
        log:
            f"outputs/logs/batches/{k}.log",
        benchmark:
            f"outputs/benchmarks/batches/{k}.tsv"
        params:
            specs=[ENTRIES[n] for n in names],
            progress=PROGRESS,
            rebuild=config["rebuild"],
        resources:
            runtime=60,
            mem_mb=4000,
        group:
            "designs"
        conda:
            "../envs/cko.yaml"
        script:
            "../scripts/build_batch.py"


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
    group:
        "designs"
    conda:
        "../envs/cko.yaml"
    script:
        "../scripts/simulate_design.py"
