# Capture (paper sections 6.1, 6.2): one parquet per run in data/captures/{scene}/.
# With no device attached the workflow simulates the runs it is configured for; captures
# dropped into data/captures/{scene}/ (e.g. by `hapfid capture --port ...`) are used too.
import re

from hapfid.capture import CAPTURE_DIR, capture_files, capture_plan

# Variant scene name -> (scene file, simulated runs): every variant of each listed file.
CAPTURE_SCENES = capture_plan(config["capture"]["scenes"])
# Sorted capture files of a scene: its simulated runs plus any *.parquet already present.
# Globbed when the Snakefile is parsed: a dropped-in capture counts from the next
# invocation, and only the rules that read that scene's captures re-run.
captures_for = lambda scene_name: capture_files(scene_name, CAPTURE_SCENES, CAPTURE_DIR)


rule capture_simulated:
    message:
        "Capture {wildcards.scene} run {wildcards.run}: no device attached, simulating"
    input:
        scene=lambda wc: CAPTURE_SCENES[wc.scene][0],
    output:
        # A simulated run is derived from its scene: it is remade when the scene changes
        # (Snakemake removes the old file first). Device captures (any other name) are made
        # by `hapfid capture`, which never replaces a file, and no rule writes them.
        capture=f"{CAPTURE_DIR}/{{scene}}/sim{{run}}.parquet",
    wildcard_constraints:
        scene="|".join(map(re.escape, CAPTURE_SCENES)),
        run=r"\d+",
    log:
        out("logs/capture/{scene}/sim{run}.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/capture_simulate.py"


rule capture_all:
    input:
        [captures_for(name) for name in CAPTURE_SCENES],
