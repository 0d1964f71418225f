# Beyond the paper: the accuracy atlas of the paper's Phantom-like display (Fig. 8's device,
# filter and band; docs/atlas.md). Settings under `atlas:` in the config override these.
ATLAS = {
    "scene": "config/scenes/fig08b_delay_damping.yaml",
    "stiffness_N_per_m": [5.0, 2000.0, 60],
    "damping_Ns_per_m": [0.0, 5.0, 51],
    "delay_s": [0.0, 0.01, 0.02],
    "n_points": 400,
    "weight": "per_decade",
    "band_hz": [0.1, 25.0],
    "chunks": 1,
} | config.get("atlas", {})


wildcard_constraints:
    atlas_chunk=r"\d+",


rule atlas_chunk:
    message:
        "Accuracy atlas of the paper's display, chunk {wildcards.atlas_chunk} of "
        "{params.chunks} ({params.n_points}-point fits per map point)"
    input:
        scene=ATLAS["scene"],
    output:
        table=out("atlas/paper_display/chunk{atlas_chunk}.parquet"),
    params:
        stiffness=ATLAS["stiffness_N_per_m"],
        damping=ATLAS["damping_Ns_per_m"],
        delay=ATLAS["delay_s"],
        n_points=ATLAS["n_points"],
        weight=ATLAS["weight"],
        band_hz=ATLAS["band_hz"],
        chunks=ATLAS["chunks"],
    log:
        out("logs/atlas/paper_display_chunk{atlas_chunk}.log"),
    # One process: at this map's 3060 points per delay a second one costs 2.7 CPU-s more for
    # no gain in wall time (decision 0142). The map is the same for any count, so a larger
    # machine's profile may raise it (`set-threads`).
    threads: 1
    priority: 3
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/atlas_chunk.py"


rule atlas_paper_display:
    message:
        "Accuracy atlas of the paper's display: {params.chunks} chunk(s) joined, its figure"
    input:
        scene=ATLAS["scene"],
        chunks=expand(out("atlas/paper_display/chunk{i}.parquet"), i=range(ATLAS["chunks"])),
    output:
        figure_files("atlas/paper_display", caption="../report/atlas.rst",
                     category="Beyond the paper"),
        table=out("atlas/paper_display.parquet"),
    params:
        weight=ATLAS["weight"],
        chunks=ATLAS["chunks"],
    log:
        out("logs/atlas/paper_display.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/atlas_paper_display.py"


rule atlas_all:
    input:
        out("atlas/paper_display.pdf"),
        out("atlas/paper_display.parquet"),
