"""Rule ``release``: seal the build's targets as ``results/{release}/`` (hapfid.release)."""

import json
import sys

from hapfid.exceptions import ReleaseError
from hapfid.release import BUILD_DIR, seal_release
from hapfid.rulescript import RuleScript, run


def main(rule: RuleScript) -> None:
    try:
        result = seal_release(BUILD_DIR, rule.params.release_dir, list(rule.input))
    except ReleaseError as exc:
        # on the run's console, where it ends, as well as in the log: nothing to dig for
        message = f"hapfid release: {exc}"
        print(message, file=sys.stderr)
        print(message, file=sys.__stderr__)
        raise SystemExit(1) from None
    state = "sealed" if result.written else "already sealed with these files"
    print(f"release {state}: {result.manifest}", file=sys.__stderr__)
    with open(rule.output.receipt, "w") as handle:
        json.dump({"release": rule.params.release_dir, "manifest": str(result.manifest),
                   "written": result.written}, handle)


if __name__ == "__main__":
    run(main, snakemake)  # noqa: F821
