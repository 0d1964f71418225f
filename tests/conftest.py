"""Shared fixtures: scenes built in code, the repository root, and the workflow run.

Two tiers (docs/testing.md): unit tests, and workflow tests (marked ``slow``) that share ONE
run of the real workflow on the small config of ``tests/data/e2e_overrides.yaml``, made once
per test run in a temporary copy of the tree (:func:`workflow_tree`). A workflow test that
changes the tree puts it back (data files, config) before it returns.

The shared run and the docs site built from it start in the background as the run is
configured (:func:`pytest_configure`), so they overlap the unit tests instead of following
them (decision 0140); under pytest-xdist every test that uses the run goes to one worker
(``xdist_group("workflow")``), because a test that changes the tree must not race another.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# One BLAS thread per test process, set before numpy loads, as Snakemake does for a 1-thread
# job: OpenBLAS's threads spin while they wait, which cost the fast tier 14 % more CPU time
# for no gain in wall time on 2 cores (decision 0140). Subprocesses inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
import yaml  # noqa: E402
from hypothesis import settings  # noqa: E402

import hapfid  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the benchmarks package: one workflow copy for tests and benchmarks
from benchmarks._common import copy_workflow  # noqa: E402

SNAKEMAKE = Path(sys.executable).with_name("snakemake")
#: Release name of the shared workflow run (results/e2e/ in the copy).
E2E_RELEASE = "e2e"
#: A test that fits, on purpose, a display whose impedance is active (Re Z < 0) in part of its
#: band (the paper's Table 1 and Fig. 8 displays above ~700 rad/s): fit_mbk's
#: CharacterizationWarning is expected there, and an error everywhere else (decision 0033).
ACTIVE_IN_BAND = pytest.mark.filterwarnings("ignore::hapfid.exceptions.CharacterizationWarning")

# CI runs a fixed set of examples (no flaky red from a fresh random draw); local runs explore.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def make_scene(
    *,
    env: str = "spring_damper",
    K: float = 50.0,
    B: float = 1.0,
    m: float = 0.1,
    b: float = 0.1,
    T: float = 0.001,
    cutoff_rad_s: float | None = 125.0,
    delay_s: float | None = 0.0,
    sampling: bool = True,
    name: str = "test_scene",
) -> hapfid.Scene:
    """Build a scene in code with the paper's defaults (only the named effects)."""
    environment = {"type": env}
    if env in ("spring", "spring_damper"):
        environment["stiffness_N_per_m"] = K
    if env in ("damper", "spring_damper"):
        environment["damping_Ns_per_m"] = B
    effects = {}
    if sampling:
        effects["sampling"] = {}
    if cutoff_rad_s is not None:
        effects["velocity_filter"] = {"cutoff_rad_s": cutoff_rad_s}
    if delay_s is not None:
        effects["delay"] = {"delay_s": delay_s}
    return hapfid.Scene.from_dict(
        {
            "name": name,
            "device": {"mass_kg": m, "damping_Ns_per_m": b},
            "environment": environment,
            "render": {"sample_period_s": T},
            "effects": effects,
        }
    )


@pytest.fixture
def root() -> Path:
    return ROOT


def run_snakemake(tree: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``snakemake ARGS`` in ``tree`` (reproducible timestamps: SOURCE_DATE_EPOCH=0)."""
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    return subprocess.run([str(SNAKEMAKE), *args], cwd=tree, env=env, capture_output=True,
                          text=True, timeout=timeout)


#: Environment variable naming the background run's directory (set by the controller, read
#: by every xdist worker): ``tree/`` (the workflow copy), ``release/`` (a snapshot of its
#: ``results/e2e`` for the docs site), ``site/``, and ``*.rc`` / ``*.log`` per step.
BACKGROUND = "HAPFID_TEST_BACKGROUND"
_BACKGROUND_KEY = pytest.StashKey[tuple[Path, subprocess.Popen]]()


def _wants_workflow(config: pytest.Config) -> bool:
    """Whether this run collects a test that uses the shared workflow run."""
    if "not slow" in (config.option.markexpr or ""):
        return False
    here = Path(config.invocation_params.dir)
    for arg in config.args or [str(ROOT / "tests")]:
        path = Path(arg.split("::")[0])
        path = path if path.is_absolute() else here / path
        if path.is_dir():
            return True
        if path.suffix == ".py" and path.exists() and "workflow_tree" in path.read_text():
            return True
    return False


def _start_background(work: Path) -> subprocess.Popen:
    """Copy the tree and start: the workflow, a snapshot of its release, the docs site."""
    overrides = yaml.safe_load((ROOT / "tests" / "data" / "e2e_overrides.yaml").read_text())
    (work / "tree").mkdir()
    tree = copy_workflow(work / "tree", overrides)
    release = tree / "results" / E2E_RELEASE
    q = shlex.quote
    sphinx = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
              "-w", str(work / "site" / "warnings.txt"), str(ROOT / "docs"),
              str(work / "site" / "html")]
    script = "\n".join([
        f"date +%s.%N > {q(str(work / 'times'))}",
        f"cd {q(str(tree))}",
        f"{q(str(SNAKEMAKE))} --quiet rules > {q(str(work / 'workflow.log'))} 2>&1",
        "rc=$?",
        f"[ $rc -eq 0 ] && cp -r {q(str(release))} {q(str(work / 'release'))}",
        f"date +%s.%N >> {q(str(work / 'times'))}",
        f"echo $rc > {q(str(work / 'workflow.rc'))}",
        "[ $rc -eq 0 ] || exit 0",
        f"mkdir -p {q(str(work / 'site'))}",
        f"HAPFID_DOCS_RELEASE={q(str(work / 'release'))} {' '.join(map(q, sphinx))} "
        f"> {q(str(work / 'site.log'))} 2>&1",
        "rc=$?",
        f"date +%s.%N >> {q(str(work / 'times'))}",
        f"echo $rc > {q(str(work / 'site.rc'))}",
    ])
    env = {**os.environ, "SOURCE_DATE_EPOCH": "0"}
    return subprocess.Popen(["sh", "-c", script], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def pytest_configure(config: pytest.Config) -> None:
    # Only the controller (or a run without xdist) starts the background run; the workers
    # inherit its directory through the environment.
    if hasattr(config, "workerinput") or BACKGROUND in os.environ or not _wants_workflow(config):
        return
    work = Path(tempfile.mkdtemp(prefix="hapfid-tests-"))
    os.environ[BACKGROUND] = str(work)
    config.stash[_BACKGROUND_KEY] = (work, _start_background(work))


def pytest_unconfigure(config: pytest.Config) -> None:
    started = config.stash.get(_BACKGROUND_KEY, None)
    if started is None:
        return
    work, process = started
    if process.poll() is None:  # interrupted run: stop the workflow and the site build
        os.killpg(process.pid, 15)
        process.wait()
    stamps = [float(t) for t in (work / "times").read_text().split()] if (
        work / "times").exists() else []
    steps = ", ".join(f"{name} {b - a:.0f} s" for name, a, b in
                      zip(("workflow", "docs site"), stamps, stamps[1:], strict=False))
    if steps:  # shown with the session's summary
        config.get_terminal_writer().line(f"background runs: {steps}")
    os.environ.pop(BACKGROUND, None)
    shutil.rmtree(work, ignore_errors=True)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    # Tests of the shared run: one xdist worker, in order; first under xdist (that worker
    # waits for the run while the others take the unit tests), last without (the unit tests
    # run while it builds).
    shared = [item for item in items if "workflow_tree" in getattr(item, "fixturenames", ())]
    # the docs site is built after the workflow: its tests last, the others meanwhile
    shared.sort(key=lambda item: "site" in item.fixturenames)
    for item in shared:
        item.add_marker(pytest.mark.xdist_group("workflow"))
    rest = [item for item in items if item not in shared]
    items[:] = shared + rest if hasattr(config, "workerinput") else rest + shared


def wait_for_step(step: str, timeout_s: float = 1800.0) -> Path:
    """Wait for a background step (``workflow`` or ``site``) and return the run's directory.

    Parameters
    ----------
    step : str
        ``"workflow"`` or ``"site"``.
    timeout_s : float
        How long to wait before failing.

    Returns
    -------
    Path
        The background directory (see :data:`BACKGROUND`).
    """
    work = Path(os.environ[BACKGROUND])
    rc_file = work / f"{step}.rc"
    deadline = time.monotonic() + timeout_s
    while not rc_file.exists() or not rc_file.read_text().strip():
        if step == "site" and (work / "workflow.rc").exists() and (
                (work / "workflow.rc").read_text().strip() not in ("", "0")):
            pytest.fail("the docs site was not built: the workflow run failed")
        if time.monotonic() > deadline:
            pytest.fail(f"background {step} did not finish within {timeout_s:.0f} s")
        time.sleep(0.2)
    if rc_file.read_text().strip() != "0":
        log = (work / f"{step}.log").read_text()
        pytest.fail(f"background {step} failed:\n{log[-6000:]}")
    return work


@pytest.fixture(scope="session")
def workflow_tree(tmp_path_factory) -> Path:
    """A copy of the tree on the small test config, with the whole workflow run once.

    Shared by every workflow test of the session; results are in ``results/e2e/``.
    """
    if BACKGROUND in os.environ:  # started by pytest_configure
        return wait_for_step("workflow") / "tree"
    overrides = yaml.safe_load((ROOT / "tests" / "data" / "e2e_overrides.yaml").read_text())
    tree = copy_workflow(tmp_path_factory.mktemp("workflow"), overrides)
    run = run_snakemake(tree, "--quiet", "rules", timeout=1800)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return tree


@pytest.fixture(scope="session")
def report(workflow_tree) -> Path:
    """The shared run's Snakemake report (``report.html`` in its tree), built once per session.

    The report's own tests (self-contained, embedded figures, captions, the page in a browser)
    read the same file.
    """
    path = workflow_tree / "report.html"
    if not path.exists():
        run = run_snakemake(workflow_tree, "--report", str(path))
        assert run.returncode == 0, run.stderr[-3000:]
    return path
