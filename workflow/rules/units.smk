rule analyze_unit:
    output:
        "outputs/units/{unit}.json",
    log:
        "outputs/logs/analyze_unit/{unit}.log",
    params:
        unit=lambda wildcards: config["units"][wildcards.unit],
    shell:
        "cko analyze --json --n {params.unit[n]} --a {params.unit[a]} --b {params.unit[b]}"
        " --c {params.unit[c]} --beta {params.unit[beta]} > {output} 2> {log}"


rule draw_figures:
    output:
        "outputs/figures/done.txt",
    log:
        "outputs/logs/draw_figures.log",
    shell:
        "cko figures --out outputs/figures > {output} 2> {log}"
