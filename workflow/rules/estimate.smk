# Estimation (paper sections 6.1, 6.2): impedance estimates and Fig. 7 from the fig07
# captures, the open-loop Phantom identification, and Fig. 8's system-identification layer.
# Every input capture comes from captures_for (capture.smk): a capture dropped into
# data/captures/{scene}/ re-runs exactly the rules that read that scene. Scene files are
# read for their variant names only (hapfid.capture.layout: YAML, no validation) at parse.
import re

from hapfid.capture.layout import scene_name, variant_names

EST = config["estimate"]
FIG07_SCENE = EST["fig07"]["scene"]
FIG07_PANELS = EST["fig07"]["panels"]
FIG07_CONDITIONS = variant_names(FIG07_SCENE)
FIG08_PANELS = config.get("fig08", {}).get("scenes", {})
FIG08_CONDITIONS = {panel: variant_names(path) for panel, path in FIG08_PANELS.items()}
# Estimate files of the named Fig. 7 conditions.
fig07_estimates = lambda names: [out(f"estimates/{name}.parquet") for name in names]
# The sec. 6.1 table's runs (and the accuracy table's): their own scene, else Fig. 7a's.
SEC61_SCENE = EST.get("sec61_scene", FIG07_SCENE)
SEC61_CONDITION = (
    scene_name(SEC61_SCENE) if "sec61_scene" in EST else FIG07_CONDITIONS[0]
)
ACCURACY = EST.get("accuracy", {})


rule estimate_condition:
    message:
        "Impedance estimate of {wildcards.scene} from its captures (smoothed DFT, section 6.1)"
    input:
        scene=FIG07_SCENE,
        captures=lambda wc: captures_for(wc.scene),
    output:
        estimate=out("estimates/{scene}.parquet"),
    params:
        settings=EST["frequency"],
    wildcard_constraints:
        scene="|".join(map(re.escape, FIG07_CONDITIONS)),
    log:
        out("logs/estimates/{scene}.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/estimate_condition.py"


rule fig07_figure:
    message:
        "{wildcards.fig}: estimated vs theoretical Bode and effective impedances"
    input:
        scene=FIG07_SCENE,
        estimates=lambda wc: fig07_estimates(
            f"{scene_name(FIG07_SCENE)}-{i}" for i in FIG07_PANELS[wc.fig]
        ),
    output:
        figure_files(
            "{fig}",
            caption="../report/fig07.rst",
            category="Rendered dynamics experiments (section 6.1)",
        ),
    params:
        figure="{fig}",
        report_description=scene_description,
    wildcard_constraints:
        fig="|".join(FIG07_PANELS),
    log:
        out("logs/{fig}.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/fig07_figure.py"


rule fig07_recoveries:
    message:
        "Fig. 7 closing numbers: estimated ES vs K and low-frequency ED vs b + B - K tau"
    input:
        scene=FIG07_SCENE,
        estimates=fig07_estimates(FIG07_CONDITIONS),
    output:
        table_files(
            "fig07_recoveries",
            caption="../report/fig07_recoveries.rst",
            category="Rendered dynamics experiments (section 6.1)",
        ),
    params:
        low_fraction=EST["low_fraction"],
    log:
        out("logs/fig07_recoveries.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/fig07_recoveries.py"


rule estimator_choices:
    message:
        "Estimator choices over the no-delay runs: method, F/X vs F/V, hold alignment, noise"
    input:
        scene=SEC61_SCENE,
        captures=lambda wc: captures_for(SEC61_CONDITION),
    output:
        table_files(
            "sec61_estimator_choices",
            caption="../report/sec61_estimator_choices.rst",
            category="Rendered dynamics experiments (section 6.1)",
        ),
    params:
        condition=SEC61_CONDITION,
        window_points=EST["frequency"]["window_points"],
        low_fraction=EST["low_fraction"],
    # The longest job of a cold run (~25 CPU-s): started first and on one core, beside the
    # one-core jobs, instead of last and alone (a two-thread job waits for both cores). A
    # larger machine's profile may give it threads (`set-threads`); the table is the same.
    threads: 1
    priority: 2
    log:
        out("logs/sec61_estimator_choices.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/estimator_choices.py"


rule sysid_open_loop:
    message:
        "Open-loop identification of the device from its chirp runs (section 6.2)"
    input:
        captures=captures_for(EST["open_loop_scene"]),
    output:
        table_files(
            "sec62_open_loop_mbk",
            caption="../report/sec62_open_loop_mbk.rst",
            category="Characterized dynamics (section 6.2)",
        ),
    params:
        settings=EST["sysid"],
    log:
        out("logs/sec62_open_loop_mbk.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/sysid_open_loop.py"


rule sysid_fig08_layer:
    message:
        "Fig. 8{wildcards.panel} system-identification layer from the condition captures"
    input:
        scene=lambda wc: FIG08_PANELS[wc.panel],
        captures=lambda wc: [c for n in FIG08_CONDITIONS[wc.panel] for c in captures_for(n)],
        theory=out("fig08/fig08{panel}_theory.parquet"),
    output:
        table_files(
            "fig08/fig08{panel}_sysid_mismatch",
            caption="../report/fig08_sysid_mismatch.rst",
            category="Characterized dynamics (section 6.2)",
        ),
        layer=out("fig08/fig08{panel}_sysid.parquet"),
    params:
        panel="{panel}",
        settings=EST["sysid"],
        captures=lambda wc: {n: captures_for(n) for n in FIG08_CONDITIONS[wc.panel]},
    wildcard_constraints:
        panel="|".join(FIG08_PANELS) or "none",
    log:
        out("logs/fig08/fig08{panel}_sysid.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/sysid_fig08_layer.py"


rule accuracy_estimation:
    message:
        "What accuracy costs: ES / ED error of each estimator against capture length"
    input:
        scene=SEC61_SCENE,
        captures=lambda wc: captures_for(SEC61_CONDITION)[: ACCURACY.get("runs", 8)],
    output:
        table_files(
            "accuracy_estimation_vs_length",
            caption="../report/accuracy_estimation_vs_length.rst",
            category="What accuracy costs",
        ),
    params:
        condition=SEC61_CONDITION,
        lengths_s=ACCURACY.get("lengths_s", [10.0, 30.0, 60.0, 120.0]),
        methods=ACCURACY.get("methods", ["welch", "h1", "paper"]),
        window_points=EST["frequency"]["window_points"],
        low_fraction=EST["low_fraction"],
    log:
        out("logs/accuracy_estimation_vs_length.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/accuracy_estimation.py"


rule accuracy_characterization:
    message:
        "What accuracy costs: the MBK characterization against grid points and tolerance"
    input:
        scene=config["table1"]["scene"],
    output:
        table_files(
            "accuracy_characterization",
            caption="../report/accuracy_characterization.rst",
            category="What accuracy costs",
        ),
    params:
        band_rad_s=config["table1"]["band_rad_s"],
        settings=ACCURACY.get("characterize", {}),
        spacing=config["characterize"].get("spacing", "log"),
        rule=config["characterize"].get("rule", "trapezoid"),
    log:
        out("logs/accuracy_characterization.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/accuracy_characterization.py"


rule estimate_all:
    input:
        expand(out("{fig}.{ext}"), fig=FIG07_PANELS, ext=FIGURE_EXTS),
        rules.fig07_recoveries.output,
        rules.estimator_choices.output,
        rules.sysid_open_loop.output,
        expand(out("fig08/fig08{panel}_sysid.parquet"), panel=FIG08_PANELS),
        expand(out("fig08/fig08{panel}_sysid_mismatch.{ext}"), panel=FIG08_PANELS,
               ext=TABLE_EXTS),
        rules.accuracy_estimation.output,
        rules.accuracy_characterization.output,
