"""hapfid.rulescript: a rule script's process ends at once after main, its outputs and log whole."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

# A rule script as Snakemake runs one: a stand-in for the ``snakemake`` object, ``main`` defined
# in ``__main__``. An atexit handler marks whether the interpreter's teardown ran.
SCRIPT = textwrap.dedent(
    """
    import atexit
    import sys
    import types

    from hapfid.rulescript import RuleScript, run

    OUT, LOG, MARK, FAIL = sys.argv[1:5]
    atexit.register(lambda: open(MARK, "w").close())


    def main(rule: RuleScript) -> None:
        out = open(OUT, "w")  # left open on purpose: its buffer must still reach the disk
        out.write("x" * 100_000)
        print("made the output", file=sys.stderr)
        print("on stdout", end="")
        if FAIL == "fail":
            raise RuntimeError("the script failed")


    smk = types.SimpleNamespace(rule="r", input={}, output={}, params={}, wildcards={},
                                config={}, log=[LOG])
    run(main, smk)
    """
)


@pytest.mark.parametrize("outcome", ["ok", "fail"])
def test_a_script_ends_without_teardown_and_keeps_its_output_and_log(tmp_path: Path, outcome):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    out, log, mark = tmp_path / "out.txt", tmp_path / "rule.log", tmp_path / "teardown"
    res = subprocess.run([sys.executable, str(script), str(out), str(log), str(mark), outcome],
                         capture_output=True, text=True, timeout=120)
    assert log.read_text().startswith("made the output\n")
    if outcome == "ok":
        assert res.returncode == 0, res.stderr
        assert res.stdout == "on stdout"
        # the open file was closed when main returned (its last reference went), not at exit
        assert out.read_text() == "x" * 100_000
        assert not mark.exists()  # the teardown (and its atexit handlers) did not run
    else:  # an error ends the process the usual way: traceback in the log, a non-zero status
        assert res.returncode == 1
        assert "RuntimeError: the script failed" in log.read_text()
        assert mark.exists()


def test_run_called_from_another_module_returns(tmp_path: Path):
    import types

    from hapfid.rulescript import run

    seen = []
    smk = types.SimpleNamespace(rule="r", input={}, output={}, params={}, wildcards={},
                                config={}, log=[])
    run(lambda rule: seen.append(rule.rule), smk)
    assert seen == ["r"]
