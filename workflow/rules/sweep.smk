# Scale-out: a sweep (config `sweeps:`) is expanded into one characterization job per chunk of
# its grid; on a cluster each chunk is one job (see workflow/profiles/slurm).
SWEEPS = config.get("sweeps", {})


rule sweep_chunk:
    message:
        "Sweep {wildcards.sweep}: characterizing chunk {wildcards.chunk}"
    input:
        scene=lambda wc: SWEEPS[wc.sweep]["scene"],
    output:
        table=out("sweeps/{sweep}/chunk{chunk}.parquet"),
    params:
        spec=lambda wc: SWEEPS[wc.sweep],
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
        table=out("sweeps/{sweep}.parquet"),
        pdf=report(
            out("sweeps/{sweep}_summary.pdf"),
            caption="../report/sweep.rst",
            category="Scale-out sweeps",
        ),
        png=out("sweeps/{sweep}_summary.png"),
        prov=out("sweeps/{sweep}_summary.prov.json"),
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
