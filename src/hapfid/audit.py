"""Audit: check an output's own bytes, then follow its provenance back to the raw inputs.

An output's record lives in its ``<stem>.prov.json`` sidecar (figures, tables) or in its
parquet file metadata under :data:`hapfid.provenance.PARQUET_KEY` (estimates, fits, layers,
captures). Each record lists its inputs with the sha256 they had when the output was made.
:func:`audit` walks that graph depth first: an input that has a record of its own is audited in
turn; one that has none (a scene file, a study file, a capture from a device) is a leaf. Every
input is re-hashed: a missing file or a changed hash is reported by name, with every output
above it in the chain marked stale. Before that, the output itself is checked: against the
hash its sidecar lists for it and, in a sealed release, against the release's MANIFEST (so an
edited table, figure or sidecar is caught, not only an edited input). Inputs recorded inside
the output tree (:data:`hapfid.provenance.IN_TREE`) are found in the audited file's own tree.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .provenance import (
    IN_TREE,
    PARQUET_KEY,
    config_value,
    file_sha256,
    read_provenance,
    sidecar_path,
)
from .release import BUILD_DIR, MANIFEST, read_manifest, tree_root

__all__ = ["AuditNode", "audit", "format_audit", "read_provenance"]


@dataclass
class AuditNode:
    """One file in an audit chain.

    Attributes
    ----------
    path : str
        The file, as recorded (relative to the audit root where it was relative).
    role : str
        The input name under which the parent recorded it (``"output"`` for the root).
    recorded_sha256, current_sha256 : str or None
        Hash recorded by the parent and hash now (``None`` if the file is missing).
    record : dict or None
        The file's own provenance record, if it has one.
    children : list of AuditNode
        Its recorded inputs.
    param_changes : list of (str, Any, Any)
        Config parameters recorded by this output whose value in the current config differs:
        ``(dotted path, recorded, current)``.
    tampered : list of str
        What is wrong with the file's own bytes (the audited output only): it differs from
        its sidecar or its MANIFEST line, or its sidecar differs from its MANIFEST line.
    """

    path: str
    role: str
    recorded_sha256: str | None
    current_sha256: str | None
    record: dict[str, Any] | None = None
    children: list[AuditNode] = field(default_factory=list)
    param_changes: list[tuple[str, Any, Any]] = field(default_factory=list)
    tampered: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``ok``, ``missing``, ``changed`` or ``tampered`` for this file alone."""
        if self.tampered:
            return "tampered"
        if self.current_sha256 is None:
            return "missing"
        if self.recorded_sha256 is not None and self.recorded_sha256 != self.current_sha256:
            return "changed"
        return "ok"

    @property
    def problems(self) -> list[AuditNode]:
        """Every missing or changed file, or file with changed parameters, in this subtree."""
        own = [self] if self.status != "ok" or self.param_changes else []
        return own + [p for c in self.children for p in c.problems]

    @property
    def stale(self) -> bool:
        """True when anything this file was made from has changed or gone."""
        return bool(self.param_changes) or any(c.problems for c in self.children)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (for ``hapfid audit --json``)."""
        rec = self.record or {}
        return {
            "path": self.path, "role": self.role, "status": self.status, "stale": self.stale,
            "recorded_sha256": self.recorded_sha256, "current_sha256": self.current_sha256,
            "rule": rec.get("rule"), "params": rec.get("params"), "code": rec.get("code"),
            "source": rec.get("source") or _capture_source(rec.get("capture")),
            "param_changes": [{"path": p, "recorded": a, "current": b}
                              for p, a, b in self.param_changes],
            "tampered": self.tampered,
            "children": [c.to_dict() for c in self.children],
        }


def audit(
    path: str | Path, root: str | Path = ".", config: Mapping[str, Any] | None = None
) -> AuditNode:
    """Audit ``path`` (a figure, table, parquet output or its sidecar) back to its raw inputs.

    Parameters
    ----------
    path : str or Path
        The output to audit.
    root : str or Path
        Directory that recorded relative paths are relative to (the workflow's directory).
    config : mapping, optional
        The current workflow configuration; every parameter an output recorded from the
        config (``record["config"]``) is compared with it and a change is named.

    Returns
    -------
    AuditNode
        The root of the chain; ``node.problems`` lists what changed, ``node.stale`` whether
        the output is out of date.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` carries no provenance record.
    """
    root = Path(root)
    target = Path(path)
    if not target.exists():
        raise FileNotFoundError(f"{target}: no such output")
    tree = tree_root(target, root)
    tampered = _own_problems(target, tree)
    try:
        record = read_provenance(target)
    except ValueError:  # a sidecar that is not JSON any more
        record = None
        tampered.append(f"its sidecar {sidecar_path(target).name} is not valid JSON (edited)")
    if record is None and not tampered:
        raise ValueError(
            f"{target}: no provenance record (no {sidecar_path(target).name} sidecar and no "
            f"'{PARQUET_KEY}' parquet metadata); is it a hapfid output?"
        )
    node = AuditNode(str(path), "output", None, file_sha256(target), record,
                     param_changes=_param_changes(record or {}, config), tampered=tampered)
    base = tree if tree is not None else root / BUILD_DIR
    node.children = _inputs(record or {}, root, base, seen={str(target.resolve())},
                            config=config)
    return node


def _own_problems(target: Path, tree: Path | None) -> list[str]:
    """The audited file against its sidecar's hash and its release's MANIFEST."""
    problems = []
    sidecar = sidecar_path(target)
    current = file_sha256(target)
    if sidecar.is_file() and sidecar.resolve() != target.resolve():
        try:
            listed = {o["path"]: o["sha256"] for o in
                      json.loads(sidecar.read_text()).get("outputs") or []}
        except (ValueError, TypeError, KeyError, AttributeError):
            listed = {}
        if target.name in listed and listed[target.name] != current:
            problems.append(f"{target.name} differs from the hash its sidecar {sidecar.name} "
                            "recorded when it was made (edited since)")
    if tree is None or not (tree / MANIFEST).is_file():
        return problems
    manifest = read_manifest(tree)
    for file in dict.fromkeys([target.resolve(), sidecar.resolve()]):
        rel = file.relative_to(tree.resolve()).as_posix()
        if rel not in manifest:
            if file.exists():
                problems.append(f"{rel} is not listed in {tree}/{MANIFEST}")
        elif not file.exists():
            problems.append(f"{rel} is listed in {tree}/{MANIFEST} but missing")
        elif file_sha256(file) != manifest[rel]:
            problems.append(f"{rel} does not match its hash in {tree}/{MANIFEST} (edited)")
    return problems


def _param_changes(record: dict[str, Any], config: Mapping[str, Any] | None):
    if config is None:
        return []
    changes = []
    for dotted, recorded in (record.get("config") or {}).items():
        try:
            current = config_value(config, dotted)
        except KeyError:
            current = None
        if _canonical(current) != _canonical(recorded):
            changes.append((dotted, recorded, current))
    return changes


def _canonical(value: Any) -> str:
    """JSON with null-valued keys dropped.

    A key the workflow records as null and a config that leaves it out mean the same
    default, so neither is a change.
    """

    def strip(v: Any) -> Any:
        if isinstance(v, Mapping):
            return {k: strip(x) for k, x in v.items() if x is not None}
        if isinstance(v, list | tuple):
            return [strip(x) for x in v]
        return v

    return json.dumps(strip(value), sort_keys=True, default=str)


def _inputs(record: dict[str, Any], root: Path, tree: Path, seen: set[str],
            config: Mapping[str, Any] | None) -> list[AuditNode]:
    children = []
    for role, entries in (record.get("inputs") or {}).items():
        for entry in entries:
            rel = entry["path"]
            base = tree if entry.get(IN_TREE) else root
            file = Path(rel) if Path(rel).is_absolute() else base / rel
            current = file_sha256(file) if file.is_file() else None
            child = AuditNode(rel, role, entry.get("sha256"), current)
            key = str(file.resolve())
            if current is not None and key not in seen:
                try:
                    child.record = read_provenance(file)
                except ValueError:  # an unreadable sidecar; its parent's hash catches the file
                    child.record = None
                if child.record is not None:
                    child.param_changes = _param_changes(child.record, config)
                    child.children = _inputs(child.record, root, tree, seen | {key}, config)
            children.append(child)
    return children


def format_audit(node: AuditNode) -> str:
    """Human-readable audit tree and verdict.

    Parameters
    ----------
    node : AuditNode
        The root of an audited chain, as returned by :func:`audit`.

    """
    lines: list[str] = []
    _format(node, lines, prefix="", last=True, top=True)
    problems = node.problems
    if node.tampered:
        lines.append("")
        lines.append(f"TAMPERED: {node.path} is not the file that was made:")
        lines += [f"  - {what}" for what in node.tampered]
        problems = [p for p in problems if p is not node or p.param_changes]
    if problems:
        lines.append("")
        lines.append(f"STALE: {node.path} no longer matches what made it:")
        for p in problems:
            if p.status not in ("ok", "tampered"):
                what = "is missing" if p.status == "missing" else (
                    f"changed (recorded {p.recorded_sha256[:12]}, now {p.current_sha256[:12]})")
                lines.append(f"  - {p.role} {p.path} {what}")
            for dotted, old, new in p.param_changes:
                lines.append(f"  - parameter {dotted} of {p.path} changed in the config: "
                             f"recorded {json.dumps(old)}, now {json.dumps(new)}")
    elif not node.tampered:
        lines.append("")
        lines.append(f"OK: {node.path} and every input of it still have their recorded hashes"
                     + (" and every recorded parameter its value." if _has_config(node) else "."))
    return "\n".join(lines)


def _format(node: AuditNode, lines: list[str], prefix: str, last: bool, top: bool) -> None:
    rec = node.record or {}
    bits = [f"[{node.status}]"]
    if rec.get("rule"):
        bits.append(f"rule={rec['rule']}")
    code = rec.get("code") or {}
    if code.get("git_commit"):
        bits.append(f"commit={code['git_commit'][:10]}{'+dirty' if code.get('git_dirty') else ''}")
    source = rec.get("source") or _capture_source(rec.get("capture"))
    if source:
        bits.append(f"source={_short(source)}")
    if node.stale:
        bits.append("STALE")
    label = node.path if top else f"{node.role}: {node.path}"
    branch = "" if top else ("└── " if last else "├── ")
    lines.append(f"{prefix}{branch}{label}  {' '.join(bits)}")
    if rec.get("params") and top:
        lines.append(f"{prefix}    params: {json.dumps(rec['params'], sort_keys=True)[:300]}")
    child_prefix = prefix + ("" if top else ("    " if last else "│   "))
    for i, child in enumerate(node.children):
        _format(child, lines, child_prefix, i == len(node.children) - 1, top=False)


def _has_config(node: AuditNode) -> bool:
    return bool((node.record or {}).get("config")) or any(_has_config(c) for c in node.children)


def _capture_source(capture: Any) -> dict[str, Any] | None:
    # A capture's record says where its samples came from: a device or the simulator.
    if not isinstance(capture, dict) or "source" not in capture:
        return None
    info = {"kind": capture["source"], "seed": capture.get("seed"), "run": capture.get("run")}
    for key in ("simulator", "device"):
        if isinstance(capture.get(key), dict):
            info.update({f"{key}.{k}": v for k, v in capture[key].items()})
    return {k: v for k, v in info.items() if v is not None}


def _short(source: Any) -> str:
    if isinstance(source, dict):
        return ",".join(f"{k}={v}" for k, v in sorted(source.items())
                        if not isinstance(v, dict | list))
    return str(source)
