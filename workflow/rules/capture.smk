# Capture (paper sections 6.1, 6.2): one parquet per run in data/captures/{scene}/.
# With no device attached the workflow simulates the runs it is configured for, sim0 ..
# sim{runs-1}; every other *.parquet in a scene's folder (e.g. from `hapfid capture --port ...`,
# which refuses the reserved names sim<N>) is a device capture and is read as one more run,
# except the device emulator's runs emu<N> unless capture.pool_emulated is set.
# Parse-time cost: the scene files' names and variant ids (YAML only) and one directory
# listing per scene; nothing of the library beyond hapfid.capture.layout is imported.
from pathlib import Path

from hapfid.capture.layout import CAPTURE_DIR, capture_files, capture_plan, simulated_file

# Variant scene name -> (scene file, simulated runs): every variant of each listed file.
CAPTURE_SCENES = capture_plan(config["capture"]["scenes"])
# Sorted capture files of a scene: its simulated runs plus the device captures present.
# Listed when the Snakefile is parsed: a dropped-in capture counts from the next
# invocation, and only the rules that read that scene's captures re-run.
captures_for = lambda scene_name: capture_files(
    scene_name,
    CAPTURE_SCENES,
    CAPTURE_DIR,
    pool_emulated=config["capture"].get("pool_emulated", False),
)
# One job per scene file writes the simulated runs of all its variants: a run takes ~30 ms,
# a job's interpreter start-up ~1.5 s, and every run of a file depends on that file alone
# (a change to it remakes them all anyway). Rule name: capture_simulated_{file stem}.
CAPTURE_JOBS = {}
for _entry in config["capture"]["scenes"]:
    _key = Path(_entry["scene"]).stem
    if _key in CAPTURE_JOBS:
        raise ValueError(f"capture.scenes: two scene files named {_key}.yaml; rename one")
    CAPTURE_JOBS[_key] = {
        name: [simulated_file(name, run) for run in range(runs)]
        for name, (scene, runs) in CAPTURE_SCENES.items()
        if scene == str(_entry["scene"])
    }

    rule:
        name:
            f"capture_simulated_{_key}"
        message:
            f"Capture {_key}: no device attached, simulating its configured runs"
        input:
            scene=_entry["scene"],
        output:
            # Remade when the scene file changes (Snakemake removes the old files first; the
            # onstart in release.smk refuses if one of them was not made by this workflow).
            [f for files in CAPTURE_JOBS[_key].values() for f in files],
        params:
            runs=CAPTURE_JOBS[_key],
        # first: every estimate waits for its captures
        priority: 1
        log:
            out(f"logs/capture/{_key}.log"),
        conda:
            "../envs/hapfid.yaml"
        script:
            "../../scripts/capture_simulate.py"


rule capture_all:
    input:
        [captures_for(name) for name in CAPTURE_SCENES],
