# Shared helpers: the release directory and the library's version.
import hapfid

RELEASE = config["release"] or hapfid.__version__
OUT = f"results/{RELEASE}"


def out(name):
    """Path of an output under the release directory."""
    return f"{OUT}/{name}"


def sweep_chunk_files(wildcards):
    """The chunk tables of a sweep (one job each; see workflow/rules/sweep.smk)."""
    from hapfid.sweep import n_chunks

    spec = config["sweeps"][wildcards.sweep]
    return expand(
        out("sweeps/{sweep}/chunk{chunk}.parquet"),
        sweep=wildcards.sweep,
        chunk=range(n_chunks(spec["grid"], spec["chunk_size"])),
    )
