"""Rule ``release``: seal the build's targets as ``results/{release}/`` (hapfid.release)."""

import json
import sys

from hapfid.exceptions import ReleaseError
from hapfid.release import BUILD_DIR, seal_release


def main(smk) -> None:  # noqa: ANN001 -- Snakemake's injected object
    try:
        result = seal_release(BUILD_DIR, smk.params.release_dir, list(smk.input))
    except ReleaseError as exc:
        message = f"hapfid release: {exc}"
        exit_code = 1
    else:
        state = "sealed" if result.written else "already sealed with these files"
        message, exit_code = f"release {state}: {result.manifest}", 0
    # on the console, where the run ends, and in the log
    print(message, file=sys.stderr)
    with open(smk.log[0], "w") as log:
        print(message, file=log)
    if exit_code:
        raise SystemExit(exit_code)
    with open(smk.output.receipt, "w") as handle:
        json.dump({"release": smk.params.release_dir, "manifest": str(result.manifest),
                   "written": result.written}, handle)


if __name__ == "__main__":
    main(snakemake)  # noqa: F821
