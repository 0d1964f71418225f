"""Rule script: one rendered-dynamics figure (Figs. 3, 4, 5, 10) from its scene."""

import sys

from hapfid import load_scene
from hapfid.plots import save_figure
from hapfid.plots.theory import theory_figure
from hapfid.provenance import provenance_record


def main(smk) -> None:
    spec = smk.params.spec
    scene = load_scene(smk.input.scene)
    fig = theory_figure(
        scene,
        models=spec.get("models", ["continuous"]),
        marks=spec.get("marks", []),
        n_points=smk.params.n_points,
    )
    record = provenance_record(
        rule=smk.rule,
        inputs={"scene": smk.input.scene},
        params={"figure": smk.wildcards.fig, "spec": dict(spec), "n_points": smk.params.n_points},
        config=smk.config,
        config_paths=[f"theory.figures.{smk.wildcards.fig}", "theory.n_points"],
    )
    save_figure(fig, smk.output.pdf.removesuffix(".pdf"), record)
    print(f"wrote {smk.output.pdf} ({len(list(scene.variants()))} variants)", file=sys.stderr)


if __name__ == "__main__":
    sys.stderr = open(snakemake.log[0], "w")  # noqa: F821
    main(snakemake)  # noqa: F821
