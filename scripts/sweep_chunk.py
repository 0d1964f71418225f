"""Rule script: characterize one chunk of a sweep's scenes."""

import sys

from hapfid import load_scene
from hapfid.provenance import provenance_record, write_parquet
from hapfid.sweep import characterize_chunk


def main(smk) -> None:
    spec = smk.params.spec
    chunk = int(smk.wildcards.chunk)
    table = characterize_chunk(
        load_scene(smk.input.scene),
        spec["grid"],
        chunk,
        spec["chunk_size"],
        band_rad_s=tuple(spec["band_rad_s"]),
        n_points=spec["n_points"],
        weight=spec["weight"],
    )
    record = provenance_record(
        rule=smk.rule,
        inputs={"scene": smk.input.scene},
        params={"sweep": smk.wildcards.sweep, "chunk": chunk, **spec},
        config=smk.config,
        config_paths=[f"sweeps.{smk.wildcards.sweep}"],
    )
    write_parquet(table, smk.output.table, record)
    print(f"chunk {chunk}: {len(table)} scenes", file=sys.stderr)


if __name__ == "__main__":
    sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
    main(snakemake)  # noqa: F821
