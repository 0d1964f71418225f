# Shared helpers: the release directory, the library's version (read from the installed
# package's metadata: importing the library would cost every parse its imports) and the
# output families every figure and table rule declares.
#
# The pattern every figure and table step follows (see docs/workflow.md):
#   output: figure_files("{fig}", caption="../report/x.rst", category="...")   # pdf, png, prov
#           table_files("{table}", caption=..., category=...)                   # csv, md, tex, prov
#   params: everything the script records (config through lookup(dpath=..., within=config),
#           wildcards as "{fig}"),
#   script: ../../scripts/x.py, whose trailer is `run(main, snakemake)` (hapfid.rulescript):
#           log redirected, rule.record() from the named input/params, rule.stem("pdf").
import math
import os
import sys
from importlib.metadata import version as _package_version

from hapfid.release import BUILD_DIR
from hapfid.rulescript import JOB_ENVIRONMENT
from hapfid.validation import check_release_name

# Snakemake (9.x) imports pandas (~0.25 s CPU) on every run that checks a job's params for a
# change, in case a param is a pandas object; none can be unless pandas is already imported.
# Hashing the params without it gives the same strings for every other value (decision 0065),
# so a no-op run does not pay for pandas. Left alone if Snakemake's internals differ.
try:
    from snakemake.persistence import PersistenceBase as _Persistence

    if isinstance(getattr(_Persistence, "_serialize_param", None), property) and all(
        hasattr(_Persistence, name)
        for name in ("_serialize_param_pandas", "_serialize_param_builtin")
    ):
        _Persistence._serialize_param = property(
            lambda self: self._serialize_param_pandas
            if "pandas" in sys.modules
            else self._serialize_param_builtin
        )
except ImportError:
    pass

# glibc's malloc settings for the jobs, which inherit them (decision 0143); a user's own kept.
for _name, _value in JOB_ENVIRONMENT.items():
    os.environ.setdefault(_name, _value)

RELEASE = check_release_name(config["release"] or _package_version("hapfid"))
# Every rule writes into the open build tree; the `release` rule seals it as RELEASE_DIR
# (release.smk, decision 0023).
OUT = BUILD_DIR
RELEASE_DIR = f"results/{RELEASE}"


def out(name):
    """Path of an output under the build tree."""
    return f"{OUT}/{name}"


def figure_files(name, caption=None, category=None):
    """Named outputs pdf, png, prov of a figure saved by hapfid.plots.save_figure.

    With a caption, the PNG and the PDF are both the report's entries: the PNG shows in any
    browser, offline and headless (an embedded PDF shows blank in many), the PDF is for print.
    """
    files = multiext(out(name), pdf=".pdf", png=".png", prov=".prov.json")
    if caption:
        files[1] = report(files[1], caption=caption, category=category)
        files[0] = report(files[0], caption=caption, category=category)
    return files


def scene_description(wildcards, input):
    """The ``description`` of the rule's scene file (input ``scene``), one line, for captions.

    A ``params`` entry named ``report_*`` is for the report only: hapfid.rulescript leaves it
    out of the provenance record.
    """
    import re

    import yaml

    with open(input.scene) as handle:
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~10x faster
        text = (yaml.load(handle, Loader=loader) or {}).get("description", "")
    text = " ".join(str(text).split())
    # literal in reStructuredText: no emphasis, substitution, interpreted text or reference
    text = re.sub(r"([*|`\\])", r"\\\1", text)
    return re.sub(r"_(?=\W|$)", r"\\_", text)


def table_files(name, caption=None, category=None, prov="prov", key=None):
    """Named outputs csv, md, tex and a sidecar (named ``prov``) of hapfid.tables.write_table.

    The CSV is the report's entry when a caption is given. With ``key``, the names are
    ``{key}_csv``, ``{key}_md``, ... (a rule writing several tables).
    """
    names = {"csv": ".csv", "md": ".md", "tex": ".tex", prov: ".prov.json"}
    if key is not None:
        names = {f"{key}_{k}": v for k, v in names.items()}
    files = multiext(out(name), **names)
    if caption:
        files[0] = report(files[0], caption=caption, category=category)
    return files


FIGURE_EXTS = ["pdf", "png", "prov.json"]
TABLE_EXTS = ["csv", "md", "tex", "prov.json"]


def sweep_chunk_files(wildcards):
    """The chunk tables of a sweep (one job each; see workflow/rules/sweep.smk).

    As many as hapfid.sweep.n_chunks counts (grid points over chunk size), computed here
    without importing the library (tests/test_sweep.py holds the two equal).
    """
    spec = config["sweeps"][wildcards.sweep]
    points = math.prod(len(values) for values in spec["grid"].values())
    return expand(
        out("sweeps/{sweep}/chunk{chunk}.parquet"),
        sweep=wildcards.sweep,
        chunk=range(math.ceil(points / int(spec["chunk_size"]))),
    )
