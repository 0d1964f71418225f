"""Rule script: Table 2 (ANOVA, regressions, sigmoid) from the study's trials."""

import sys
from dataclasses import asdict

from hapfid.perception import analyze, read_trials, table2
from hapfid.provenance import provenance_record
from hapfid.tables import write_table


def main(smk) -> None:
    trials, source = read_trials(smk.input.trials)
    stats = analyze(trials, sigmoid_x=smk.params.sigmoid_x, confidence=smk.params.confidence_level)
    record = provenance_record(
        rule=smk.rule,
        inputs={"trials": smk.input.trials},
        params={"sigmoid_x": smk.params.sigmoid_x, "confidence": smk.params.confidence_level},
        extra={
            "trials_source": source["trials_source"],
            "anova": {name: asdict(st.anova) for name, st in stats.items()},
        },
        config=smk.config,
        config_paths=["perception.sigmoid_x", "perception.confidence_level"],
    )
    caption = (
        f"Table 2: statistics for perceived dynamics ({source['trials_source']} trials; "
        f"{100 * smk.params.confidence_level:g} % confidence intervals)"
    )
    write_table(table2(stats), smk.output.csv.removesuffix(".csv"), record, caption=caption)
    print(f"wrote {smk.output.csv} from {len(trials)} trials", file=sys.stderr)


if __name__ == "__main__":
    sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
    main(snakemake)  # noqa: F821
