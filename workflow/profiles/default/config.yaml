# Local default profile (Snakemake uses workflow/profiles/default automatically).
cores: 2
printshellcmds: true
rerun-incomplete: true
