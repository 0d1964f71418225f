# Scale-out: a sweep (config `sweeps:`) is expanded into one characterization job per chunk of
# its grid; on a cluster each chunk is one job (see profiles/slurm).
SWEEPS = config.get("sweeps", {})


rule sweep_chunk:
    message:
        "Sweep {wildcards.sweep}: characterizing chunk {wildcards.chunk}"
    input:
        scene=lookup(dpath="sweeps/{sweep}/scene", within=config),
    output:
        table=out("sweeps/{sweep}/chunk{chunk}.parquet"),
    params:
        sweep="{sweep}",
        chunk="{chunk}",
        spec=lookup(dpath="sweeps/{sweep}", within=config),
        method=config["characterize"]["method"],
    wildcard_constraints:
        sweep="|".join(SWEEPS),
        chunk=r"\d+",
    log:
        out("logs/sweeps/{sweep}/chunk{chunk}.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/sweep_chunk.py"


rule sweep_summary:
    message:
        "Sweep {wildcards.sweep}: gathering chunks into one table and figure"
    input:
        chunks=sweep_chunk_files,
    output:
        figure_files(
            "sweeps/{sweep}_summary", caption="../report/sweep.rst", category="Scale-out sweeps"
        ),
        table=out("sweeps/{sweep}.parquet"),
    params:
        sweep="{sweep}",
    wildcard_constraints:
        sweep="|".join(SWEEPS),
    log:
        out("logs/sweeps/{sweep}_summary.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/sweep_summary.py"


rule sweep_all:
    input:
        expand(out("sweeps/{sweep}_summary.pdf"), sweep=SWEEPS),
        expand(out("sweeps/{sweep}.parquet"), sweep=SWEEPS),
