"""Rule script: gather a sweep's chunks into one table and its summary figure."""

import sys

import pandas as pd

from hapfid.plots import save_figure
from hapfid.plots.sweep import sweep_figure
from hapfid.provenance import provenance_record, write_parquet


def main(smk) -> None:
    table = pd.concat([pd.read_parquet(p) for p in smk.input.chunks], ignore_index=True)
    record = provenance_record(
        rule=smk.rule,
        inputs={"chunks": list(smk.input.chunks)},
        params={"sweep": smk.wildcards.sweep},
    )
    write_parquet(table, smk.output.table, record)
    figure = sweep_figure(table, title=f"sweep {smk.wildcards.sweep}: {len(table)} scenes")
    save_figure(figure, smk.output.pdf.removesuffix(".pdf"), record)


if __name__ == "__main__":
    sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
    main(snakemake)  # noqa: F821
