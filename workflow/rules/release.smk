# Releases (decision 0023): every rule writes into the open build tree results/build/, where
# Snakemake reruns exactly what a change touches; the `release` rule then seals the paper's
# targets, and every build file their provenance reaches, as results/{release}/ with a
# MANIFEST. A sealed release is never written again: sealing a build that differs from it is
# refused (set a new `release:`, and only this rule runs), an identical build is a no-op.
from snakemake.exceptions import WorkflowError

from hapfid.capture.layout import not_made_by_workflow


onstart:
    # sim<N> names are reserved for the workflow's simulated runs: a file there that the
    # simulator did not write (a device capture, one copied in by hand) is never replaced.
    foreign = not_made_by_workflow(
        f for files in CAPTURE_JOBS.values() for runs in files.values() for f in runs
    )
    if foreign:
        raise WorkflowError(
            "refusing to simulate over captures the workflow did not make:\n  "
            + "\n  ".join(foreign)
            + "\nsim<N> names are reserved for simulated runs: rename these (e.g. dev<N>.parquet)."
        )


rule release:
    message:
        f"Seal the build as release {RELEASE} (results/{RELEASE}/ with its MANIFEST)"
    input:
        rules.theory_all.input,
        rules.capture_all.input,
        rules.estimate_all.input,
        rules.diagrams_all.input,
        rules.sweep_all.input,
        rules.characterize_all.input,
        rules.perception_all.input,
        rules.atlas_all.input,
    output:
        # a receipt outside the release: Snakemake removes a job's outputs before it runs,
        # and a sealed release must never be touched by that
        receipt=f"results/.receipts/{RELEASE}.json",
    params:
        release_dir=RELEASE_DIR,
    log:
        out("logs/release.log"),
    localrule: True
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/release_seal.py"
