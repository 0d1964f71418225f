"""Provenance: what made an output (inputs with hashes, parameters, code, package versions).

One record format for every output. Figures and tables carry it in a ``<name>.prov.json``
sidecar, parquet files in their file metadata under the key ``PARQUET_KEY``.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
from collections.abc import Mapping, Sequence
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

__all__ = [
    "IN_TREE",
    "PARQUET_KEY",
    "TRACKED_PACKAGES",
    "code_version",
    "config_value",
    "creation_time",
    "file_sha256",
    "package_versions",
    "provenance_record",
    "read_parquet_provenance",
    "read_provenance",
    "read_sidecar",
    "sidecar_path",
    "write_parquet",
    "write_sidecar",
]

PARQUET_KEY = "hapfid.provenance"
#: Flag of an input entry whose ``path`` is relative to the output tree that holds the
#: record (the workflow's build tree, or a sealed release copied from it), not to the workflow
#: directory: such a file travels with its release, so a sealed copy's records stay true
#: (decision 0023).
IN_TREE = "in_tree"
TRACKED_PACKAGES = (
    "hapfid", "numpy", "scipy", "matplotlib", "cvxpy", "clarabel", "pandas", "pyarrow",
    "statsmodels", "snakemake",
)


def file_sha256(path: str | Path, chunk: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes.

    Parameters
    ----------
    path : str or Path
        The file to hash.
    chunk : int, optional
        Bytes read at a time.

    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


@cache
def package_versions() -> dict[str, str]:
    """Installed versions of the packages that shape the results."""
    out = {}
    for name in TRACKED_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = platform.python_version()
    return out


@cache
def code_version(repo: str | Path | None = None) -> dict[str, Any]:
    """Git commit and dirty flag of the source tree (``None`` outside a git checkout)."""
    cwd = Path(repo) if repo else Path(__file__).resolve().parent

    def git(*args: str) -> str | None:
        try:
            res = subprocess.run(
                ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return res.stdout.strip()

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {
        "package_version": package_versions()["hapfid"],
        "git_commit": commit,
        "git_dirty": bool(status) if commit else None,
    }


def creation_time() -> str:
    """ISO-8601 UTC time; ``SOURCE_DATE_EPOCH`` (reproducible builds) wins when set."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (
        _dt.datetime.fromtimestamp(int(epoch), _dt.UTC)
        if epoch
        else _dt.datetime.now(_dt.UTC).replace(microsecond=0)
    )
    return when.isoformat()


def provenance_record(
    *,
    rule: str,
    inputs: Mapping[str, str | Path | list[str | Path]] | None = None,
    params: Mapping[str, Any] | None = None,
    extra: Mapping[str, Any] | None = None,
    config: Mapping[str, Any] | None = None,
    config_paths: Sequence[str] = (),
    tree: str | Path | None = None,
) -> dict[str, Any]:
    """Build the provenance record of one output.

    Parameters
    ----------
    rule : str
        The workflow rule (or library entry point) that made the output.
    inputs : mapping, optional
        Input name -> path or list of paths; each is hashed (sha256) now.
    params : mapping, optional
        The parameters used (JSON-serializable).
    extra : mapping, optional
        Anything else worth recording (e.g. a capture's source).
    config : mapping, optional
        The workflow configuration the parameters came from.
    config_paths : sequence of str
        Dotted paths into ``config`` (e.g. ``"theory.n_points"``) whose values made this
        output; they are recorded so that ``hapfid audit`` can name a parameter that has
        changed in the config since.
    tree : str or Path, optional
        The output tree the record is written into: inputs inside it are recorded relative
        to it, flagged :data:`IN_TREE` (other inputs keep their path as given).

    Returns
    -------
    dict
        JSON-serializable record.

    """
    hashed: dict[str, list[dict[str, Any]]] = {}
    for key, value in (inputs or {}).items():
        paths = value if isinstance(value, list | tuple) else [value]
        hashed[key] = [_input_entry(Path(p), tree) for p in paths]
    record = {
        "schema": "hapfid.provenance/1",
        "rule": rule,
        "inputs": hashed,
        "params": _jsonable(dict(params or {})),
        "code": code_version(),
        "packages": package_versions(),
        "created": creation_time(),
    }
    if config_paths:
        record["config"] = {path: _jsonable(config_value(config or {}, path))
                            for path in config_paths}
    if extra:
        record.update(_jsonable(dict(extra)))
    return record


def _input_entry(path: Path, tree: str | Path | None) -> dict[str, Any]:
    entry: dict[str, Any] = {"path": str(path), "sha256": file_sha256(path)}
    if tree is not None:
        base = Path(tree).resolve()
        full = path.resolve()
        if full.is_relative_to(base):
            entry.update(path=full.relative_to(base).as_posix(), **{IN_TREE: True})
    return entry


def config_value(config: Mapping[str, Any], path: str) -> Any:
    """The value at a dotted ``path`` of a nested mapping (``KeyError`` names the path).

    Parameters
    ----------
    config : mapping
        A nested mapping (the workflow config).
    path : str
        Dotted path, e.g. ``"theory.n_points"``.

    """
    node: Any = config
    for key in path.split("."):
        if not isinstance(node, Mapping) or key not in node:
            raise KeyError(f"config has no {path!r} (missing {key!r})")
        node = node[key]
    return node


def sidecar_path(output: str | Path) -> Path:
    """``fig03_spring.pdf`` -> ``fig03_spring.prov.json`` (one sidecar per output stem).

    Parameters
    ----------
    output : str or Path
        An output file (any suffix) or its stem.

    """
    p = Path(output)
    return p.with_name(p.name.split(".")[0] + ".prov.json")


def write_sidecar(output: str | Path, record: Mapping[str, Any], files: list[Path]) -> Path:
    """Write the sidecar of an output stem, listing each produced file with its sha256.

    The files sit beside their sidecar and are listed by name, so a release copied elsewhere
    keeps a true sidecar.

    Parameters
    ----------
    output : str or Path
        The output stem (or any of its files).
    record : mapping
        The provenance record.
    files : list of Path
        The files produced for this stem (hashed into the sidecar).

    """
    record = dict(record)
    record["outputs"] = [{"path": Path(f).name, "sha256": file_sha256(f)} for f in files]
    path = sidecar_path(output)
    path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    return path


def read_sidecar(output: str | Path) -> dict[str, Any]:
    """Read the sidecar of an output (figure, table).

    Parameters
    ----------
    output : str or Path
        An output file (any suffix) or its stem.

    """
    return json.loads(sidecar_path(output).read_text())


def write_parquet(
    table: Any,
    path: str | Path,
    record: Mapping[str, Any],
    extra_metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write a DataFrame to parquet with its provenance record in the file metadata.

    The record is stored as JSON under :data:`PARQUET_KEY` (without its ``created`` time, so
    the file's bytes are reproducible), beside pandas' own metadata, and
    each ``extra_metadata`` entry as JSON under its own key; the file is written to a temporary
    name and renamed, so a reader never sees half a file.

    Parameters
    ----------
    table : pandas.DataFrame or pyarrow.Table
        The data to write.
    path : str or Path
        The parquet file to write.
    record : mapping
        The provenance record (stored as JSON under ``hapfid.provenance``).
    extra_metadata : mapping, optional
        Further JSON-serializable metadata entries.

    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    meta = dict(arrow.schema.metadata or {})
    # Without its creation time, as a figure embeds it: the same inputs give the same bytes
    # (a capture keeps its own start_time; the file's mtime says when it was written).
    embedded = {k: v for k, v in dict(record).items() if k != "created"}
    meta[PARQUET_KEY.encode()] = json.dumps(_jsonable(embedded), sort_keys=True).encode()
    for key, value in (extra_metadata or {}).items():
        meta[key.encode()] = json.dumps(_jsonable(value), sort_keys=True).encode()
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(arrow.replace_schema_metadata(meta), tmp)
    tmp.replace(path)
    return path


def read_parquet_provenance(path: str | Path) -> dict[str, Any] | None:
    """The provenance record in a parquet file's metadata, or ``None`` if it has none.

    Parameters
    ----------
    path : str or Path
        A parquet file.

    """
    import pyarrow.parquet as pq

    raw = (pq.read_schema(path).metadata or {}).get(PARQUET_KEY.encode())
    return json.loads(raw) if raw else None


def read_provenance(path: str | Path) -> dict[str, Any] | None:
    """The provenance record of a file: its sidecar, or its parquet metadata; else ``None``.

    Parameters
    ----------
    path : str or Path
        An output (figure, table) with a ``.prov.json`` sidecar, or a parquet file with the
        record in its metadata.

    """
    path = Path(path)
    sidecar = sidecar_path(path)
    if sidecar.is_file() and sidecar != path:
        return json.loads(sidecar.read_text())
    if path.suffix == ".prov.json" or path.name.endswith(".prov.json"):
        return json.loads(path.read_text())
    if path.suffix == ".parquet" and path.is_file():
        import pyarrow as pa

        try:
            return read_parquet_provenance(path)
        except pa.ArrowInvalid:  # a damaged file: its hash already tells the audit it changed
            return None
    return None


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=_default))


def _default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot record {type(obj).__name__} in provenance")
