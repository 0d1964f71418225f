"""Hostile arguments, files and budgets given to the ``hapfid`` command: outcome, time, memory.

The same deterministic cases (:func:`cases`) run against whichever hapfid is importable, each
in its own process under a memory limit and a timeout, so the table can be measured on the
commit where the work started and on the current tree::

    PYTHONPATH=/tmp/before/src python benchmarks/hostile_cli.py --label before \
        --workflow /tmp/before
    python benchmarks/hostile_cli.py --label after

Outcomes of a case (issue 29's columns):

* ``clear`` -- exit status 2 (1 for a workflow config), one line on stderr of at most 2000
  characters naming the argument or file, no traceback (a valid input: accepted);
* ``unclear`` -- refused, but on several lines or without the name;
* ``silent_wrong`` -- accepted although invalid (or, for ``margin --json``, not JSON);
* ``crash_or_hang`` -- a traceback, a kill by the memory limit, or more than the timeout.

The time and peak memory of each refusal are measured in its process (from before the CLI is
imported to its return; ``ru_maxrss``), and summarized per category: issue 29 asks at most
2 s and 500 MB. ``tests/test_hostile_cli.py`` runs the same cases in-process.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "config" / "scenes"
S05 = str(SCENES / "fig05b_spring_damper_delay.yaml")
F07 = str(SCENES / "fig07_spring_damper_delay.yaml")
MAX_MESSAGE = 2000
#: Limits of one case's process: a refusal must come well inside them.
CASE_MEMORY_BYTES = 3 * 2**30
CASE_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class Case:
    """One hostile invocation: ``hapfid ARGV``, the name its refusal must carry."""

    category: str
    name: str
    argv: tuple[str, ...]
    names: str
    valid: bool = False
    json_stdout: bool = False
    env: dict = field(default_factory=dict, hash=False, compare=False)


_SCENE = """\
name: {name}
device: {{mass_kg: 0.1, damping_Ns_per_m: 0.1}}
environment: {{type: spring_damper, stiffness_N_per_m: 50.0, damping_Ns_per_m: 1.0}}
render: {{sample_period_s: {T}}}
effects: {effects}
excitation: {excitation}
"""


def _scene(tmp: Path, name: str, effects: str = "{sampling: {}}", excitation: str = "{}",
           T: float = 0.001, extra: str = "") -> str:
    path = tmp / f"{name}.yaml"
    path.write_text(_SCENE.format(name=name, effects=effects, excitation=excitation, T=T) + extra)
    return str(path)


def _files(tmp: Path) -> dict[str, str]:
    """The files the cases name: a plain file, logs, hostile scenes."""
    import numpy as np
    from scipy import io

    (tmp / "a_file").write_text("not a directory\n")
    files = {"file": str(tmp / "a_file"), "under": str(tmp / "a_file" / "sub")}
    t = np.arange(1000) * 1e-3
    io.savemat(tmp / "good.mat", {"t": t, "x": np.sin(t), "f": np.cos(t)})
    raw = (tmp / "good.mat").read_bytes()
    (tmp / "truncated.mat").write_bytes(raw[: len(raw) // 2])
    (tmp / "empty.mat").write_bytes(b"")
    io.savemat(tmp / "complex.mat", {"t": t, "x": np.sin(t) + 1j * np.cos(t), "f": np.cos(t)})
    (tmp / "one_row.csv").write_text("t,x,f\n0,0,0\n")
    (tmp / "log.csv").write_text("t,x,f\n" + "".join(f"{k * 1e-3:.6f},0,0\n" for k in range(500)))
    files.update({k: str(tmp / f"{k}.{ext}") for k, ext in (
        ("truncated", "mat"), ("empty", "mat"), ("complex", "mat"), ("one_row", "csv"),
        ("log", "csv"))})
    files["delay_1e6"] = _scene(tmp, "delay_1e6", "{sampling: {}, delay: {delay_s: 1000.0}}")
    files["delay_2e4"] = _scene(tmp, "delay_2e4", "{sampling: {}, delay: {delay_s: 20.0}}")
    files["unsampled"] = _scene(tmp, "unsampled", "{}")
    files["f_stop"] = _scene(tmp, "f_stop", excitation="{type: white_noise, f_stop_hz: 600.0}")
    files["chirp"] = _scene(tmp, "chirp", excitation="{type: chirp, f_stop_hz: 900.0}")
    files["sine"] = _scene(tmp, "sine", excitation="{type: sine, frequency_hz: 2000.0}")
    files["ids"] = _scene(tmp, "ids", extra="variants:\n  - {label: a, id: x, set: {}}\n"
                          "  - {label: b, id: x, set: {}}\n")
    files["non_utf8"] = str(tmp / "non_utf8.yaml")
    Path(files["non_utf8"]).write_bytes(_SCENE.format(
        name="n\xe9", effects="{}", excitation="{}", T=0.001).encode("latin-1"))
    variants = "".join(f"  - {{label: v{i}, id: v{i}, set: {{effects.delay.delay_s: 0.001}}}}\n"
                       for i in range(60000))
    files["big_list"] = _scene(tmp, "big_list", extra="variants:\n" + variants)
    return files


def _numeric() -> list[tuple[str, tuple[str, ...], str, tuple[str, ...]]]:
    """(command, valid argv, option, hostile values) of the number-valued options."""
    out = "OUT"
    theory = ("theory", S05, "-o", out)
    capture = ("capture", "--scene", F07, "--variant", "td00ms", "--simulate", "--duration",
               "0.5", "--out-dir", out)
    plan = ("study", "plan", "--experiment", "delay_damping", "--participants", "3",
            "--studies", "1", "--max-participants", "4")
    sched = ("study", "schedule", "--experiment", "delay_damping", "--participants", "2",
             "--seed", "1", "-o", out)
    design = ("design", S05, "--stiffness", "50", "--damping", "1", "--points", "50")
    atlas = ("atlas", S05, "--stiffness", "10:100:2", "--damping", "0.5:1:2", "--points", "50",
             "-o", f"{out}/a.parquet")
    imp = ("import", "LOG", "--scene", F07, "--variant", "td00ms", "--map",
           "time=t,position=x,force=f,command=0", "--out-dir", out)
    return [
        ("theory", theory, "--points", ("-5", "0", "1", "abc")),
        ("characterize", ("characterize", S05, "-o", out), "--points", ("0", "nan")),
        ("characterize", ("characterize", S05, "-o", out), "--band", ("1e-300 1e300", "5 1",
                                                                       "nan 10")),
        ("capture", capture, "--duration", ("nan", "0", "-1", "inf")),
        ("capture", capture, "--silent-timeout", ("0", "nan")),
        ("estimate", ("estimate", "CAPTURE", "-o", out), "--sysid-cutoff-hz", ("-1", "nan")),
        ("estimate", ("estimate", "CAPTURE", "-o", out), "--window-points", ("0",)),
        ("atlas", atlas, "--band", ("abc", "1:2:3", "5:1")),
        ("atlas", atlas, "--stiffness", ("abc", "1:nan:3")),
        ("atlas", atlas, "--chunk", ("5/2", "x")),
        ("design", design, "--tolerance", ("abc", "-5%", "0")),
        ("design", design, "--stiffness", ("nan", "-1")),
        ("import", imp, "--sample-period", ("0", "nan", "-1")),
        ("study plan", plan, "--effect", ("slope=nan", "slope=inf")),
        ("study plan", plan, "--weber", ("-1", "nan")),
        ("study plan", plan, "--alpha", ("2", "0")),
        ("study plan", plan, "--target-power", ("1.5",)),
        ("study plan", plan, "--studies", ("-3", "0")),
        ("study plan", plan, "--levels", ("5,5,5", "x")),
        ("study plan", plan, "--trials-per-level", ("3",)),
        ("study schedule", sched, "--levels", ("x=", "delay_damping=")),
        ("study schedule", sched, "--participants", ("0",)),
    ]


def cases(tmp: Path, capture: str | None = None) -> list[Case]:
    """Every case, its files made under ``tmp``; ``capture`` is a capture file to estimate.

    Parameters
    ----------
    tmp : Path
        A scratch directory.
    capture : str, optional
        A capture of ``fig07_spring_damper_delay-td00ms`` (the estimate cases need one).

    Returns
    -------
    list of Case

    """
    f = _files(tmp)
    out = str(tmp / "out")
    swap = {"OUT": out, "LOG": f["log"], "CAPTURE": capture or f["log"]}
    found: list[Case] = []

    def add(category, name, argv, names, **kw):
        argv = tuple(swap.get(a, a.replace("OUT", out)) for a in argv)
        found.append(Case(category, name, argv, names, **kw))

    for command, base, option, values in _numeric():
        for value in values:
            add("numeric arguments", f"{command} {option} {value}",
                (*base, option, *value.split(" ")), option)
    for command, base in (("theory", ("theory", S05, "-o")),
                          ("characterize", ("characterize", S05, "-o")),
                          ("capture", ("capture", "--scene", F07, "--variant", "td00ms",
                                       "--simulate", "--duration", "0.5", "--out-dir")),
                          ("schedule", ("study", "schedule", "--experiment", "delay_damping",
                                        "--participants", "2", "--seed", "1", "-o"))):
        for what in ("file", "under"):
            add("output paths", f"{command} out {what}", (*base, f[what]), f["file"])
    add("output paths", "atlas -o a directory", ("atlas", S05, "--stiffness", "10:100:2",
        "--damping", "1", "--points", "50", "-o", str(tmp)), str(tmp))
    for value in ("../../x", "a/b"):
        add("names", f"schedule --prefix {value}", ("study", "schedule", "--experiment",
            "delay_damping", "--participants", "2", "--seed", "1", "-o", out, "--prefix",
            value), "--prefix")
        add("names", f"capture --run {value}", ("capture", "--scene", F07, "--variant",
            "td00ms", "--simulate", "--duration", "0.5", "--out-dir", out, "--run", value),
            "--run")
    runs = tmp / "runs"
    runs.mkdir()
    (runs / "r1.parquet").write_bytes(b"")  # the first capture of run r1
    add("names", "capture into an existing run", ("capture", "--scene", F07, "--variant",
        "td00ms", "--simulate", "--duration", "0.5", "--out-dir", str(runs), "--run", "r1"),
        "--run r1")
    for command in ("theory", "characterize", "margin"):
        add("budgets", f"{command} delay 1e6 samples", (command, f["delay_1e6"], "-o", out),
            f["delay_1e6"])
    add("budgets", "capture delay 1e6 samples", ("capture", "--scene", f["delay_1e6"],
        "--simulate", "--duration", "0.5", "--out-dir", out), f["delay_1e6"])
    add("budgets", "theory --points 1e9", ("theory", S05, "-o", out, "--points", "1000000000"),
        "--points")
    add("budgets", "margin delay 2e4 samples", ("margin", f["delay_2e4"], "-o", out),
        f["delay_2e4"])
    add("budgets", "atlas 1e7 points", ("atlas", S05, "--stiffness", "1:1e6:100000",
        "--damping", "0:1:100", "--points", "100", "-o", f"{out}/big.parquet"), "--chunk")
    add("budgets", "capture --duration 1e6", ("capture", "--scene", F07, "--variant", "td00ms",
        "--simulate", "--duration", "1e6", "--out-dir", out), F07)
    add("budgets", "study plan 100000 participants", ("study", "plan", "--experiment",
        "delay_damping", "--participants", "100000"), "--participants")
    add("budgets", "scene list of 4 MB", ("theory", f["big_list"], "-o", out), f["big_list"])
    for key in ("f_stop", "chirp", "sine", "ids", "non_utf8"):
        add("scene door", key, ("capture", "--scene", f[key], "--simulate", "--duration", "0.5",
            "--out-dir", out), f[key])
    for key in ("empty", "truncated", "complex", "one_row"):
        add("log files", key, ("import", f[key], "--scene", F07, "--variant", "td00ms", "--map",
            "time=t,position=x,force=f,command=0", "--out-dir", out), f[key])
    add("valid", "margin --json of an unsampled scene", ("margin", f["unsampled"], "--json"),
        "", valid=True, json_stdout=True)
    add("valid", "schedule", ("study", "schedule", "--experiment", "delay_damping",
        "--participants", "2", "--seed", "1", "-o", out, "--prefix", "lab.A-"), "", valid=True)
    return found


# --- running one case --------------------------------------------------------------------------
_CHILD = r"""
import io, json, os, resource, sys, time, traceback
argv, report, limit = json.loads(sys.argv[1]), sys.argv[2], int(sys.argv[3])
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
err, out = io.StringIO(), io.StringIO()
sys.stderr, sys.stdout = err, out
start, cpu = time.perf_counter(), time.process_time()
status, crashed = 0, False
try:
    from hapfid.cli import main
    status = main(argv) or 0
except SystemExit as exc:
    status = exc.code if isinstance(exc.code, int) else 1
except BaseException:
    crashed = True
    traceback.print_exc(file=err)
    status = 1
seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
with open(report, "w") as fh:
    json.dump({"status": status, "crashed": crashed, "stderr": err.getvalue(),
               "stdout": out.getvalue(), "seconds": seconds, "cpu_seconds": cpu_seconds,
               "max_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}, fh)
"""


def run_case(case: Case, env: dict, report: Path) -> dict:
    """Run one case in its own process: the child's report, or a hang/kill."""
    cmd = [sys.executable, "-c", _CHILD, json.dumps(list(case.argv)), str(report),
           str(CASE_MEMORY_BYTES)]
    report.unlink(missing_ok=True)
    try:
        subprocess.run(cmd, env={**env, **case.env}, timeout=CASE_TIMEOUT_S, check=False,
                       capture_output=True)
    except subprocess.TimeoutExpired:
        return {"outcome": "crash_or_hang", "why": f"no answer in {CASE_TIMEOUT_S:g} s"}
    if not report.exists():
        return {"outcome": "crash_or_hang", "why": "killed (memory limit?)"}
    result = json.loads(report.read_text())
    result["outcome"] = classify(case, result)
    return result


def classify(case: Case, result: dict) -> str:
    """The outcome of a case from its exit status, stderr and stdout."""
    lines = [line for line in result["stderr"].splitlines() if line.strip()]
    if result["crashed"] or "Traceback" in result["stderr"]:
        return "crash_or_hang"
    if case.valid:
        if result["status"] != 0:
            return "unclear"
        if case.json_stdout:
            try:
                json.loads(result["stdout"], parse_constant=_no_constant)
            except ValueError:
                return "silent_wrong"
        return "clear"
    if result["status"] == 0:
        return "silent_wrong"
    ok = (result["status"] == 2 and len(lines) == 1 and len(lines[0]) <= MAX_MESSAGE
          and case.names in lines[0])
    return "clear" if ok else "unclear"


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not JSON")


# --- workflow config -------------------------------------------------------------------------
def run_config(tmp: Path, workflow: Path, env: dict) -> list[dict]:
    """``runs: 0`` with no device capture and a non-UTF-8 config.yaml, by ``snakemake -n``."""
    import time

    sys.path.insert(0, str(ROOT))
    from benchmarks._common import copy_workflow

    rows = []
    snakemake = [str(Path(sys.executable).with_name("snakemake")), "-n", "--cores", "1"]
    for name in ("runs: 0", "non-UTF-8 config.yaml"):
        work = copy_workflow(tmp / f"wf_{len(rows)}", source=workflow)
        config = work / "config" / "config.yaml"
        text = config.read_text()
        if name == "runs: 0":
            config.write_text(text.replace("phantom_open_loop.yaml, runs: 5",
                                           "phantom_open_loop.yaml, runs: 0"))
        else:
            config.write_bytes(text.encode() + b"# \xff\xfe\n")
        start = time.perf_counter()
        run = subprocess.run(snakemake, cwd=work, env=env, capture_output=True, text=True,
                             timeout=600, check=False)
        lines = [line for line in (run.stdout + run.stderr).splitlines()
                 if line.strip() and not line.startswith(("Using workflow", "Config file",
                                                           "Building DAG", "Assuming"))]
        text = "\n".join(lines)
        if run.returncode == 0:
            outcome = "silent_wrong"
        elif "Traceback" in text or "Error in file" in text and len(lines) > 1:
            outcome = "crash_or_hang" if "Traceback" in text else "unclear"
        else:
            outcome = "clear" if len(lines) == 1 and "config" in text else "unclear"
        rows.append({"category": "workflow config", "name": name, "outcome": outcome,
                     "seconds": time.perf_counter() - start, "stderr": text[-300:]})
        shutil.rmtree(work, ignore_errors=True)
    return rows


# --- the table ---------------------------------------------------------------------------------
def _summary(rows: list[dict]) -> dict[str, dict]:
    table: dict[str, dict] = defaultdict(Counter)
    costs: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        table[row["category"]]["cases"] += 1
        table[row["category"]][row["outcome"]] += 1
        if row["outcome"] == "clear" and "seconds" in row and row["category"] != "valid":
            costs[row["category"]].append(row)
    out = {}
    for name, counts in table.items():
        entry = dict(counts)
        for key, column, scale in (("max_cpu_seconds", "cpu_seconds", 1),
                                   ("max_seconds", "seconds", 1),
                                   ("max_rss_mb", "max_rss_bytes", 1e6)):
            values = [r[column] / scale for r in costs.get(name, []) if column in r]
            if values:  # a workflow config case (snakemake -n) has its wall time only
                entry[key] = round(max(values), 3 if scale == 1 else 1)
        out[name] = entry
    return out


def _markdown(summary: dict[str, dict]) -> str:
    lines = ["| category | cases | clear | unclear | silent wrong | crash or hang | refusal: "
             "max CPU s | max wall s | max MB |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, c in summary.items():
        cells = [c.get(k, 0) for k in ("cases", "clear", "unclear", "silent_wrong",
                                        "crash_or_hang")]
        cells += [c.get(k, "-") for k in ("max_cpu_seconds", "max_seconds", "max_rss_mb")]
        lines.append(f"| {name} | " + " | ".join(map(str, cells)) + " |")
    return "\n".join(lines)


def compare(before: Path, after: Path) -> str:
    """The docs' table: outcome counts before -> after, and the cost of the refusals after."""
    old, new = (_summary(json.loads(Path(p).read_text())["cases"]) for p in (before, after))
    lines = ["| category | cases | clear | unclear | silent wrong | crash or hang | refusal "
             "after: max CPU s, wall s, MB |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, c in new.items():
        b = old.get(name, {})
        cells = [f"{b.get(k, 0)} → {c.get(k, 0)}" if k != "cases" else str(c.get(k, 0))
                 for k in ("cases", "clear", "unclear", "silent_wrong", "crash_or_hang")]
        cost = ", ".join(f"{c[k]:.{d}f}" if k in c else "-" for k, d in (
            ("max_cpu_seconds", 2), ("max_seconds", 2), ("max_rss_mb", 0)))
        cost = "-" if cost == "-, -, -" else cost
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {cost} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run every case and write ``results/benchmarks/hostile_cli_{label}.{json,md}``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--label", default="after")
    parser.add_argument("--workflow", default=str(ROOT), help="tree whose workflow is copied")
    parser.add_argument("--skip-config", action="store_true")
    parser.add_argument("--out", default=str(ROOT / "results" / "benchmarks"))
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE.json", "AFTER.json"),
                        help="only print the before -> after table of two runs")
    args = parser.parse_args(argv)
    if args.compare:
        print(compare(*map(Path, args.compare)))
        return 0
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    rows = []
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        capture = tmp / "capture.parquet"
        setup = (f"import hapfid; from hapfid.capture.logs import write_capture; s = hapfid."
                 f"load_scene({F07!r}).variant('fig07_spring_damper_delay-td00ms'); "
                 f"write_capture(hapfid.simulate(s, 4.0, seed=1), {str(capture)!r})")
        subprocess.run([sys.executable, "-c", setup], env=env, check=True)
        for case in cases(tmp, str(capture)):
            result = run_case(case, env, tmp / "report.json")
            rows.append({"category": case.category, "name": case.name, **result})
            shutil.rmtree(tmp / "out", ignore_errors=True)
            if os.environ.get("HAPFID_VERBOSE") and result["outcome"] != "clear":
                print(f"  {case.category}: {case.name}: {result['outcome']}: "
                      f"{(result.get('stderr') or result.get('why', ''))[-200:]!r}",
                      file=sys.stderr)
        if not args.skip_config:
            rows += run_config(tmp, Path(args.workflow), env)
    summary = _summary(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"hostile_cli_{args.label}.json").write_text(
        json.dumps({"summary": summary, "cases": [
            {k: v for k, v in r.items() if k not in ("stdout",)} for r in rows]}, indent=1))
    text = _markdown(summary)
    (out / f"hostile_cli_{args.label}.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
