# Rendered dynamics (paper sections 2-4, Appendix): Figs. 2, 3, 4a/b, 5a/b and 10.

THEORY_FIGURES = config["theory"]["figures"]


rule theory_figure:
    message:
        "Theory figure {wildcards.fig}: closed-loop impedance and effective impedances"
    input:
        scene=lambda wc: THEORY_FIGURES[wc.fig]["scene"],
    output:
        pdf=report(
            out("{fig}.pdf"),
            caption="../report/theory_figure.rst",
            category="Rendered dynamics (sections 2-4)",
        ),
        png=out("{fig}.png"),
        prov=out("{fig}.prov.json"),
    params:
        spec=lambda wc: THEORY_FIGURES[wc.fig],
        n_points=config["theory"]["n_points"],
    wildcard_constraints:
        fig="|".join(THEORY_FIGURES),
    log:
        out("logs/{fig}.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/theory_figure.py"


rule effective_impedance_chart:
    message:
        "Fig. 2: effective impedances by phase of Z"
    output:
        pdf=report(
            out("fig02_effective_impedance_chart.pdf"),
            caption="../report/fig02.rst",
            category="Rendered dynamics (sections 2-4)",
        ),
        png=out("fig02_effective_impedance_chart.png"),
        prov=out("fig02_effective_impedance_chart.prov.json"),
    log:
        out("logs/fig02_effective_impedance_chart.log"),
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/fig02_chart.py"


rule theory_all:
    input:
        rules.effective_impedance_chart.output,
        expand(out("{fig}.{ext}"), fig=THEORY_FIGURES, ext=["pdf", "png", "prov.json"]),
