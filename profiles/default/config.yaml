# Local default profile: Snakemake loads profiles/default (next to the top-level Snakefile)
# by itself, so a plain `snakemake` uses it. --workflow-profile none skips it.
cores: 2
printshellcmds: true
rerun-incomplete: true
# Snakemake's default ILP scheduler runs the CBC solver each time it picks jobs: ~600 solves,
# ~18 CPU-s of a cold run on 2 cores. The greedy one picks in microseconds (issue 14).
scheduler: greedy
