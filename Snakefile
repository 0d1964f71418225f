# hapfid: reproduce Colonnese et al. (IEEE ToH 2015) end to end.
# `snakemake --cores 2` builds every figure and table into results/build/ and seals them
# as results/{release}/ (workflow/rules/release.smk).
from snakemake.utils import min_version, validate

from hapfid.validation import config_door, config_file_door

min_version("9.0")

config_file_door("config/config.yaml")  # UTF-8 and YAML first: one line, not a traceback


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


config_door(config, workflow.configfiles)  # hapfid's door: bounded, one-line refusals
validate(config, schema="workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/theory.smk"
include: "workflow/rules/capture.smk"
include: "workflow/rules/estimate.smk"
include: "workflow/rules/diagrams.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/characterize.smk"
include: "workflow/rules/perception.smk"
include: "workflow/rules/displays.smk"
include: "workflow/rules/device.smk"
include: "workflow/rules/project.smk"
include: "workflow/rules/atlas.smk"
include: "workflow/rules/release.smk"


rule all:
    default_target: True
    input:
        rules.release.output,
