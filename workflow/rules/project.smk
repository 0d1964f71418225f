# One project for the CLI and the workflow (hapfid.project, docs/your-own-display.md): the
# workflow runs in its project folder and reads data/captures/ there; the CLI writes there from
# any folder. Said on the console where it matters: a $HAPFID_ROOT naming another folder than
# this run's, and, when `displays` is asked for, each display condition without a capture.
from pathlib import Path

from hapfid.project import ROOT_ENV


def requested(target):
    """Whether ``target`` is on the command line (Snakemake 9 sets its DAG settings, with the
    targets, only after the parse; best effort: a run through the API is not seen)."""
    return target in sys.argv[1:]


if os.environ.get(ROOT_ENV):
    _root = Path(os.environ[ROOT_ENV]).expanduser().resolve()
    if _root != Path.cwd().resolve():
        print(
            f"hapfid: ${ROOT_ENV} = {_root} but this workflow runs in {Path.cwd()}: the CLI "
            f"writes to {_root}; run snakemake --directory {_root} (or unset {ROOT_ENV})",
            file=sys.stderr,
        )

if requested("displays"):
    for _condition in DISPLAY_CONDITIONS:
        if not display_captures(_condition):
            print(
                f"{_condition}: 0 captures in {CAPTURE_DIR}/{_condition}/ — estimate skipped",
                file=sys.stderr,
            )
