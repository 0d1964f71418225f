"""Rule script: `snakemake capture_device`, one device session (hapfid.capture.session)."""

import sys

from hapfid.capture.session import DeviceRun, capture_device
from hapfid.exceptions import HapfidError
from hapfid.rulescript import RuleScript, run


def console(line: str) -> None:
    """A line in the log and on the run's console."""
    print(line, file=sys.stderr)
    if sys.__stderr__ is not None and sys.__stderr__ is not sys.stderr:
        print(line, file=sys.__stderr__)


def main(rule: RuleScript) -> None:
    plan = [DeviceRun(*entry) for entry in rule.params.plan]
    stand = "no device runs captured; the simulated runs stand"
    if not plan:
        console(f"capture_device: device.scenes is empty in the config: {stand}")
    elif not rule.params.port:
        console(f"capture_device: device.port is not set in the config: {stand}")
    else:
        try:
            report = capture_device(plan, rule.params.port, baudrate=rule.params.baudrate,
                                    silent_timeout_s=rule.params.silent_timeout_s, say=console)
        except HapfidError as exc:  # a scene a device cannot run, a device lost mid-run
            console(f"capture_device: {exc}")
            raise
        if report.no_device:
            console(f"capture_device: {report.no_device}: {stand}")
        else:
            console(f"capture_device: {len(report.written)} run(s) recorded, "
                    f"{len(report.kept)} already there; the next run of the workflow "
                    "(snakemake displays) estimates them")


if __name__ == "__main__":
    run(main, snakemake)  # noqa: F821
