"""Rule script: simulate one capture run of a scene (no device attached)."""

import sys

from hapfid.capture import simulate_run


def main(smk) -> None:
    run = int(smk.wildcards.run)
    print(
        f"no device attached: simulating {smk.wildcards.scene} run {run} from {smk.input.scene}",
        file=sys.stderr,
    )
    capture = simulate_run(
        smk.input.scene, smk.wildcards.scene, run, smk.output.capture, rule=smk.rule
    )
    info = capture.info
    print(
        f"wrote {smk.output.capture}: {len(capture)} samples at T = "
        f"{info['sample_period_s']} s, seed {info['seed']}, source {info['source']} "
        f"({info['simulator']['path']} path)",
        file=sys.stderr,
    )


if __name__ == "__main__":
    sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
    main(snakemake)  # noqa: F821
