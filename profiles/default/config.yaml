# Local default profile: Snakemake loads profiles/default (next to the top-level Snakefile)
# by itself, so a plain `snakemake` uses it. --workflow-profile none skips it.
cores: 2
printshellcmds: true
rerun-incomplete: true
# Snakemake's default ILP scheduler runs the CBC solver each time it picks jobs,
# each a process (596 in one cold run). The greedy one needs no solver (decision 0141).
scheduler: greedy
