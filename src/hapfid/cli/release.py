"""``hapfid audit``, ``hapfid diff`` and ``hapfid release``: provenance and releases."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ._registry import Runner, subcommand
from ._types import number

__all__: list[str] = []


@subcommand("audit", "trace an output back to its captures, study files, scenes and code")
def _audit(parser: argparse.ArgumentParser) -> Runner:
    parser.add_argument("path", help="a figure, table or parquet output (or its .prov.json)")
    parser.add_argument("--root", default=".", help="workflow directory (default: .)")
    parser.add_argument("--config", default="config/config.yaml",
                        help="current workflow config, to name changed parameters "
                             "(default: config/config.yaml under --root; '' to skip)")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    return _run_audit


def _run_audit(args: argparse.Namespace) -> int:
    import yaml

    from ..audit import audit, format_audit
    from ..exceptions import ReleaseError

    root = Path(args.root)
    config = None
    if args.config:
        config_file = root / args.config
        if config_file.is_file():
            config = yaml.safe_load(config_file.read_text())
    try:
        node = audit(args.path, root=root, config=config)
    except ReleaseError as exc:  # its release's MANIFEST is not well formed: tampered
        print(f"hapfid audit: TAMPERED: {exc}", file=sys.stderr)
        return 1
    except (FileNotFoundError, ValueError) as exc:
        print(f"hapfid audit: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(node.to_dict(), indent=2) if args.json else format_audit(node))
    return 1 if node.problems else 0


@subcommand("diff", "which figures and tables differ between two releases, and which numbers")
def _diff(parser: argparse.ArgumentParser) -> Runner:
    parser.add_argument("release_a", help="results/{release} directory or release name")
    parser.add_argument("release_b", help="results/{release} directory or release name")
    parser.add_argument("--rtol", type=number(at_least=0), default=0.0,
                        help="relative tolerance below which a number has not moved")
    parser.add_argument("--atol", type=number(at_least=0), default=0.0,
                        help="absolute tolerance beside --rtol (for rounding-level quantities)")
    return _run_diff


def _release_dir(name: str) -> Path:
    path = Path(name)
    return path if path.is_dir() else Path("results") / name


def _run_diff(args: argparse.Namespace) -> int:
    from ..exceptions import ReleaseError
    from ..release import diff_releases

    try:
        diff = diff_releases(_release_dir(args.release_a), _release_dir(args.release_b),
                             rtol=args.rtol, atol=args.atol)
    except ReleaseError as exc:
        print(f"hapfid diff: TAMPERED: {exc}", file=sys.stderr)
        return 1
    except FileNotFoundError as exc:
        print(f"hapfid diff: {exc}", file=sys.stderr)
        return 2
    print(diff.format())
    return 0 if diff.identical else 1


@subcommand("release", "check a sealed release against its MANIFEST (--force: seal it anew)")
def _release(parser: argparse.ArgumentParser) -> Runner:
    parser.add_argument("release", help="results/{release} directory or release name")
    parser.add_argument("--force", action="store_true",
                        help="write the MANIFEST from the files present, after checking each "
                             "against its provenance, and list what changed")
    return _run_release


def _run_release(args: argparse.Namespace) -> int:
    from ..exceptions import ReleaseError
    from ..release import reseal_release

    folder = _release_dir(args.release)
    try:
        result = reseal_release(folder, force=args.force)
    except ReleaseError as exc:
        print(f"hapfid release: {exc}", file=sys.stderr)
        return 1
    except FileNotFoundError as exc:
        print(f"hapfid release: {exc}", file=sys.stderr)
        return 2
    for line in result.changes:
        print(f"re-sealed, {line}")
    state = "sealed anew" if result.written else "sealed and intact"
    print(f"{folder}: {state} ({result.manifest})")
    return 0
