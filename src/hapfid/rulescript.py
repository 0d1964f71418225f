"""The trailer shared by every workflow rule script (``scripts/*.py``).

A rule script is a ``main(rule)`` function and two lines::

    from hapfid.rulescript import RuleScript, run


    def main(rule: RuleScript) -> None:
        scene = load_scene(rule.input.scene)
        record = rule.record(config_paths=["theory.n_points"])
        save_figure(theory_figure(scene), rule.stem("pdf"), record)


    if __name__ == "__main__":
        run(main, snakemake)  # noqa: F821

:func:`run` sends the script's stderr (messages, warnings and a traceback) to the rule's log
and calls ``main`` with a :class:`RuleScript`: the Snakemake object's ``input``, ``output``,
``params``, ``wildcards`` and ``config``, a provenance record built from the named inputs and
parameters (:meth:`RuleScript.record`) and the stem of a ``multiext`` output family
(:meth:`RuleScript.stem`). The library never imports Snakemake: the object is passed in.
"""

from __future__ import annotations

import gc
import logging
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from .provenance import provenance_record
from .release import BUILD_DIR

__all__ = ["JOB_ENVIRONMENT", "RuleScript", "output_stem", "run"]

#: Environment for a rule script's process, set by the workflow for the jobs it starts
#: (decision 0143). A job does numpy work on arrays of a few MB; glibc's malloc hands such
#: blocks back to the kernel when they are freed and page-faults the next one in afresh (3 of
#: the sec. 6.1 job's 21 CPU-s were system time). These keep freed blocks of up to 32 MB, and
#: up to 256 MB in all, in the process's heap for reuse. Other C libraries ignore the names.
JOB_ENVIRONMENT = {
    "MALLOC_MMAP_THRESHOLD_": str(32 * 2**20),
    "MALLOC_TRIM_THRESHOLD_": str(256 * 2**20),
}


def output_stem(path: str) -> str:
    """``results/0.1.0/fig03_spring.prov.json`` -> ``results/0.1.0/fig03_spring``.

    Parameters
    ----------
    path : str
        An output path; everything from the first dot of its file name on is dropped (the
        directories may contain dots, e.g. a release ``0.1.0``).

    Returns
    -------
    str
        The path without its extension(s).
    """
    head, sep, name = str(path).rpartition("/")
    return head + sep + name.split(".", 1)[0]


def _named(items: Any) -> dict[str, Any]:
    """Named entries of a Snakemake ``Namedlist`` (a list of files becomes a list of str)."""
    out = {}
    for key, value in items.items():
        out[key] = str(value) if isinstance(value, str) else list(map(str, value))
    return out


class RuleScript:
    """What a rule script gets from Snakemake, plus its provenance record.

    Parameters
    ----------
    smk : object
        The ``snakemake`` object Snakemake injects into a rule script (anything with
        ``rule``, ``input``, ``output``, ``params``, ``wildcards``, ``config``, ``log``; and
        ``threads``, 1 if absent).
    """

    def __init__(self, smk: Any) -> None:
        self.smk = smk
        self.rule: str = smk.rule
        self.input = smk.input
        self.output = smk.output
        self.params = smk.params
        self.wildcards = smk.wildcards
        self.config: Mapping[str, Any] = smk.config
        self.threads: int = int(getattr(smk, "threads", 1))

    def stem(self, name: str) -> str:
        """The stem of the named output (``output.pdf`` -> its path without ``.pdf``).

        Parameters
        ----------
        name : str
            Name of an output of the rule (e.g. ``"pdf"``, ``"csv"`` of a ``multiext``).

        Returns
        -------
        str
            The path without extension, as :func:`hapfid.plots.save_figure` and
            :func:`hapfid.tables.write_table` take it.
        """
        return output_stem(getattr(self.output, name))

    def record(
        self,
        *,
        inputs: Mapping[str, Any] | None = None,
        params: Mapping[str, Any] | None = None,
        config_paths: Sequence[str] = (),
        extra: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """The provenance record of this job's outputs.

        Parameters
        ----------
        inputs : mapping, optional
            Input name -> path(s) to hash; default: every named input of the rule.
        params : mapping, optional
            Parameters to record; default: every named ``params`` entry of the rule but the
            ``report_*`` ones (caption text for the report).
        config_paths : sequence of str
            Dotted config paths the parameters came from (``hapfid audit`` checks them).
        extra : mapping, optional
            Anything else worth recording.

        Returns
        -------
        dict
            The record (see :func:`hapfid.provenance.provenance_record`).
        """
        return provenance_record(
            rule=self.rule,
            inputs=_named(self.input) if inputs is None else inputs,
            params=_named_params(self.params) if params is None else params,
            extra=extra,
            config=self.config,
            config_paths=config_paths,
            tree=BUILD_DIR,
        )


def _named_params(params: Any) -> dict[str, Any]:
    # ``report_*`` params feed the report's captions only (e.g. a scene's description)
    return {key: value for key, value in params.items() if not key.startswith("report_")}


def run(main: Callable[[RuleScript], None], smk: Any) -> None:
    """Run a rule script's ``main`` with its stderr in the rule's log.

    Parameters
    ----------
    main : callable
        The script's ``main(rule: RuleScript)``.
    smk : object
        The ``snakemake`` object of the job. Its first log file (if any) receives everything
        written to stderr, including the traceback of an error, which ends the job; a
        :class:`~hapfid.exceptions.StabilityWarning` is printed on the run's console too.

    Notes
    -----
    In the script's own process (``main`` defined in ``__main__``) the process ends as soon
    as ``main`` returns, without the interpreter's teardown (:func:`_end_job`); called from
    another module, ``run`` returns.
    """
    if smk.log:
        # Left redirected: the job's process ends with the script, and an uncaught error's
        # traceback (printed after main returns) must reach the log too.
        sys.stderr = open(smk.log[0], "w", buffering=1)  # noqa: SIM115
        _stability_on_console(smk.rule)
    # A script's own process (main is its __main__'s function), not a caller's: what was
    # imported stays for the process's life, so collections need not walk it again.
    job = main.__module__ == "__main__"
    if job:
        gc.freeze()
    main(RuleScript(smk))
    if job:
        _end_job()


def _end_job() -> None:
    """End a rule script's process once its outputs are written, skipping the teardown.

    Tearing down an interpreter that holds numpy, scipy, pandas and matplotlib costs about
    0.2 CPU-s, in every job (decision 0141). Every output is closed by then (files are written in
    ``with`` blocks or by libraries that close them); what is still buffered is the log and
    the console, flushed here. Only the script's own process ends: ``main`` must be the
    ``__main__`` module's function, so a caller running :func:`run` in its process is left
    alone. An error in ``main`` still ends the usual way, its traceback in the log.
    """
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    os._exit(0)


def _stability_on_console(rule: str) -> None:
    """Also print every StabilityWarning on the run's console, not only into the log."""
    import warnings

    from .exceptions import StabilityWarning

    shown = warnings.showwarning

    def tee(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        shown(message, category, filename, lineno, file, line)
        if issubclass(category, StabilityWarning) and sys.__stderr__ is not None:
            print(f"WARNING ({rule}): {message}", file=sys.__stderr__)

    warnings.showwarning = tee
