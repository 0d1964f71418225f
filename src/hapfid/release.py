"""Releases: the workflow builds in an open tree, and a release is a sealed copy of it.

The model (decision 0023):

* The workflow writes every output into one open build tree, :data:`BUILD_DIR`, where
  Snakemake's own bookkeeping (file times, parameters, code, inputs) reruns exactly what a
  change touches, a new capture included.
* Its last job, ``release``, *seals* the build as ``results/{release}/``
  (:func:`seal_release`): the paper's targets and every build file their provenance reaches
  are checked against their sidecars and the hashes their users recorded, copied, and listed
  in a ``MANIFEST`` (one ``sha256  path`` line per file, sorted). Nothing else is copied, so a
  release holds only its own targets and what they were made from.
* A sealed release is never written again: sealing into it a build that differs is refused
  (set a new ``release:``); sealing an identical build is a no-op. Re-sealing on purpose is
  ``hapfid release DIR --force``, which lists what it changes.
* Provenance records paths inside the tree relative to it (:data:`hapfid.provenance.IN_TREE`),
  so a sealed copy's records hold in place and audit against its own files.

:func:`verify_release` checks a release's files against its MANIFEST; :func:`diff_releases`
says what changed between two releases (and which files of each were tampered with).
File permissions are not used for sealing: CI and many lab machines run as root, for whom
read-only files are writable. The threat model is accidental or single-file edits; nothing is
signed.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from .exceptions import ReleaseError
from .provenance import IN_TREE, file_sha256, read_provenance, sidecar_path

__all__ = [
    "BUILD_DIR",
    "MANIFEST",
    "ReleaseCheck",
    "ReleaseDiff",
    "SealResult",
    "closure",
    "diff_releases",
    "is_finished",
    "read_manifest",
    "reseal_release",
    "seal_release",
    "tree_root",
    "verify_release",
]

MANIFEST = "MANIFEST"
#: The open tree the workflow builds into, relative to the workflow directory.
BUILD_DIR = "results/build"
_SKIP_DIRS = {"logs", ".snakemake"}


def _tree_files(tree: Path) -> list[Path]:
    return sorted(
        p for p in tree.rglob("*")
        if p.is_file() and p.name != MANIFEST
        and not (_SKIP_DIRS & set(p.relative_to(tree).parts[:-1]))
    )


def tree_root(path: str | Path, workdir: str | Path = ".") -> Path | None:
    """The output tree a file belongs to: the nearest sealed release above it, or the build.

    Parameters
    ----------
    path : str or Path
        A file of a release or of the build tree.
    workdir : str or Path
        The workflow directory (where :data:`BUILD_DIR` lives).

    Returns
    -------
    Path or None
        The tree's directory, or None when the file is in neither.
    """
    full = Path(path).resolve()
    build = (Path(workdir) / BUILD_DIR).resolve()
    for folder in full.parents:
        if (folder / MANIFEST).is_file() or folder == build:
            return folder
    return None


def read_manifest(release_dir: str | Path) -> dict[str, str]:
    """``{relative path: sha256}`` of a sealed release.

    Parameters
    ----------
    release_dir : str or Path
        A sealed release directory.

    Raises
    ------
    FileNotFoundError
        Without a MANIFEST.
    ReleaseError
        On a line that is not ``<64 hex digits>  <relative path>``.
    """
    path = Path(release_dir) / MANIFEST
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no MANIFEST; is {Path(release_dir).name} a sealed "
                                "release? (snakemake --cores 2 seals one)")
    out = {}
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        digest, sep, rel = line.partition("  ")
        if not (sep and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)
                and rel and not Path(rel).is_absolute() and ".." not in Path(rel).parts):
            raise ReleaseError(f"{path}, line {number}: {line[:80]!r} is not '<sha256>  "
                               "<relative path>'; the MANIFEST was edited (restore it)")
        out[rel] = digest
    return out


def is_finished(release_dir: str | Path) -> bool:
    """True when the directory is a sealed release (it has a MANIFEST).

    Parameters
    ----------
    release_dir : str or Path
        A release directory (``results/{release}``).

    """
    return (Path(release_dir) / MANIFEST).is_file()


def _record_of(path: Path) -> dict | None:
    try:
        return read_provenance(path)
    except ValueError:  # an unreadable sidecar: its hash tells the checks it was edited
        return None


def closure(tree: str | Path, targets: Iterable[str | Path]) -> list[Path]:
    """The targets, their sidecars, the files those list and every tree file reached.

    A sidecar lists every file of its output stem (a figure's PDF and PNG), so a target's
    twin comes with it; the inputs a record flags :data:`~hapfid.provenance.IN_TREE` are
    followed in turn.

    Parameters
    ----------
    tree : str or Path
        The build tree (or a release).
    targets : iterable of path
        Files of the tree (absolute, or relative to the current directory).

    Returns
    -------
    list of Path
        Sorted files of the tree.
    """
    tree = Path(tree).resolve()
    seen: set[Path] = set()
    stack = [Path(t).resolve() for t in targets]
    while stack:
        path = stack.pop()
        if path in seen or not path.is_file() or not path.is_relative_to(tree):
            continue
        seen.add(path)
        sidecar = sidecar_path(path)
        if sidecar.is_file():
            stack.append(sidecar.resolve())
        record = _record_of(path) or {}
        for entries in (record.get("inputs") or {}).values():
            stack += [tree / e["path"] for e in entries if e.get(IN_TREE)]
        if path.name.endswith(".prov.json"):
            stack += [path.parent / o["path"] for o in record.get("outputs") or []]
    return sorted(seen)


def _inconsistent(tree: Path, files: list[Path]) -> list[str]:
    """Files whose bytes differ from what their sidecar or their users recorded."""
    problems = []
    current = {p: file_sha256(p) for p in files}
    for path in files:
        record = _record_of(path)
        if record is None:
            continue
        if path.name.endswith(".prov.json"):
            for out in record.get("outputs") or []:
                made = path.parent / out["path"]
                if made in current and current[made] != out["sha256"]:
                    problems.append(f"{made.relative_to(tree)}: differs from its sidecar "
                                    f"{path.name} (edited since it was made)")
        for entries in (record.get("inputs") or {}).values():
            for e in entries:
                used = tree / e["path"]
                if e.get(IN_TREE) and used in current and current[used] != e["sha256"]:
                    problems.append(f"{used.relative_to(tree)}: differs from the hash "
                                    f"{path.relative_to(tree)} recorded for it")
    return sorted(set(problems))


@dataclass(frozen=True)
class SealResult:
    """What :func:`seal_release` did.

    Attributes
    ----------
    manifest : Path
        The release's MANIFEST.
    written : bool
        False when the release was already sealed with the same files (nothing written).
    changes : list of str
        With ``force``, what re-sealing changed (``changed: x``, ``added: y``, ``removed: z``).
    """

    manifest: Path
    written: bool
    changes: list[str] = field(default_factory=list)


def _changes(old: dict[str, str], new: dict[str, str]) -> list[str]:
    return ([f"changed: {k}" for k in sorted(old.keys() & new.keys()) if old[k] != new[k]]
            + [f"added: {k}" for k in sorted(new.keys() - old.keys())]
            + [f"removed: {k}" for k in sorted(old.keys() - new.keys())])


def _same_but_for_the_time(release_dir: Path, tree: Path, change: str) -> bool:
    """Whether a changed sidecar's record differs only in its ``created`` time.

    A rebuild that made the same files writes a new creation time; that is no change of the
    release, which keeps the sidecar it holds.
    """
    kind, _, rel = change.partition(": ")
    if kind != "changed" or not rel.endswith(".prov.json"):
        return False
    try:
        a, b = (json.loads((folder / rel).read_text()) for folder in (release_dir, tree))
    except (OSError, ValueError):
        return False
    return isinstance(a, dict) and isinstance(b, dict) and (
        {k: v for k, v in a.items() if k != "created"}
        == {k: v for k, v in b.items() if k != "created"})


def _listing(items: list[str], limit: int = 20) -> str:
    return "\n  ".join(items[:limit]) + (f"\n  ... and {len(items) - limit} more"
                                          if len(items) > limit else "")


def seal_release(tree: str | Path, release_dir: str | Path, targets: Iterable[str | Path],
                 force: bool = False) -> SealResult:
    """Seal the build tree's targets as a release: checked, copied, listed in a MANIFEST.

    Parameters
    ----------
    tree : str or Path
        The build tree (:data:`BUILD_DIR`).
    release_dir : str or Path
        ``results/{release}``.
    targets : iterable of path
        The release's targets in the tree; with their sidecars and the tree files their
        provenance reaches, they are what the release holds (:func:`closure`).
    force : bool
        Re-seal a sealed release whose files differ (the changes are returned).

    Returns
    -------
    SealResult

    Raises
    ------
    ReleaseError
        When a file differs from what its sidecar or its users recorded (never sealed, even
        forced), or the release is sealed with other files and ``force`` is off, or the
        folder exists, is not a release and ``force`` is off.
    """
    tree, release_dir = Path(tree).resolve(), Path(release_dir)
    files = closure(tree, targets)
    bad = _inconsistent(tree, files)
    if bad:
        raise ReleaseError(f"refusing to seal {release_dir}: {len(bad)} file(s) of {tree} do "
                           f"not match their provenance:\n  {_listing(bad)}\nRebuild them "
                           "(snakemake --forcerun RULE) or restore them.")
    new = {p.relative_to(tree).as_posix(): file_sha256(p) for p in files}
    changes: list[str] = []
    if is_finished(release_dir):
        old = read_manifest(release_dir)
        changes = [c for c in _changes(old, new)
                   if not _same_but_for_the_time(release_dir, tree, c)]
        if not changes:
            return SealResult(release_dir / MANIFEST, written=False)
        if not force:
            raise ReleaseError(
                f"{release_dir} is a sealed release and this build differs from it in "
                f"{len(changes)} file(s):\n  {_listing(changes)}\nThe build is kept in {tree}: "
                "set a new `release:` in config/config.yaml (or --config release=NAME) to seal "
                "it as a new release (only the release job runs), or re-seal this one on "
                f"purpose with `hapfid release {release_dir} --force`.")
    elif release_dir.exists() and any(release_dir.iterdir()) and not force:
        raise ReleaseError(f"{release_dir} exists and is not a sealed release (no MANIFEST): "
                           "move it away, or choose another `release:`")
    _write_release(tree, files, release_dir, new)
    return SealResult(release_dir / MANIFEST, written=True, changes=changes)


def _write_release(tree: Path, files: list[Path], release_dir: Path,
                   manifest: dict[str, str]) -> None:
    """Copy into a fresh folder, write its MANIFEST, then swap it in (no half release)."""
    partial = release_dir.with_name(f".{release_dir.name}.partial")
    shutil.rmtree(partial, ignore_errors=True)
    for path in files:
        target = partial / path.relative_to(tree)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, target)
    (partial / MANIFEST).write_text("".join(f"{d}  {r}\n" for r, d in sorted(manifest.items())))
    if release_dir.exists():
        old = release_dir.with_name(f".{release_dir.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(release_dir, old)
        os.replace(partial, release_dir)
        shutil.rmtree(old)
    else:
        release_dir.parent.mkdir(parents=True, exist_ok=True)
        os.replace(partial, release_dir)


@dataclass
class ReleaseCheck:
    """A release's files against its MANIFEST and their sidecars.

    Attributes
    ----------
    edited : list of str
        Listed files whose bytes differ from their MANIFEST hash (the file or the MANIFEST
        line was edited, or the file was swapped in from elsewhere).
    missing : list of str
        Listed files that do not exist.
    extra : list of str
        Files in the release that its MANIFEST does not list.
    inconsistent : list of str
        Files that differ from what their sidecar or their users recorded.
    """

    edited: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    extra: list[str] = field(default_factory=list)
    inconsistent: list[str] = field(default_factory=list)

    @property
    def intact(self) -> bool:
        """True when every file matches the MANIFEST and its provenance."""
        return not (self.edited or self.missing or self.extra or self.inconsistent)

    def lines(self, release: str) -> list[str]:
        """One line per problem, naming the release and the file.

        Parameters
        ----------
        release : str
            The release's name or folder, as the lines should name it.
        """
        return ([f"{release}: {p} does not match its MANIFEST hash (edited, or swapped in)"
                 for p in self.edited]
                + [f"{release}: {p} is listed in its MANIFEST but missing" for p in self.missing]
                + [f"{release}: {p} is not listed in its MANIFEST (added since sealing)"
                   for p in self.extra]
                + [f"{release}: {p}" for p in self.inconsistent])


def verify_release(release_dir: str | Path) -> ReleaseCheck:
    """Check a sealed release: every file against its MANIFEST hash and its provenance.

    Parameters
    ----------
    release_dir : str or Path
        A sealed release directory.

    Raises
    ------
    FileNotFoundError, ReleaseError
        Without a MANIFEST, or with one that is not well formed (:func:`read_manifest`).
    """
    release_dir = Path(release_dir)
    listed = read_manifest(release_dir)
    present = {p.relative_to(release_dir).as_posix(): p for p in _tree_files(release_dir)}
    check = ReleaseCheck(
        missing=sorted(k for k in listed if k not in present),
        extra=sorted(k for k in present if k not in listed),
    )
    check.edited = sorted(k for k in listed.keys() & present.keys()
                          if file_sha256(present[k]) != listed[k])
    check.inconsistent = _inconsistent(release_dir.resolve(),
                                       [p.resolve() for p in present.values()])
    return check


def reseal_release(release_dir: str | Path, force: bool = False) -> SealResult:
    """``hapfid release DIR``: check a sealed release; with ``force``, seal its files anew.

    Parameters
    ----------
    release_dir : str or Path
        A release directory: sealed, or a workflow release whose MANIFEST is gone.
    force : bool
        Write the MANIFEST from the files present (after checking them against their
        provenance); the changes are returned.

    Raises
    ------
    FileNotFoundError
        When the folder does not exist or holds no workflow output (no provenance sidecar).
    ReleaseError
        When a file differs from its provenance, or (unforced) when the release is not
        intact.
    """
    release_dir = Path(release_dir)
    files = [p.resolve() for p in _tree_files(release_dir)] if release_dir.is_dir() else []
    if not any(p.name.endswith(".prov.json") for p in files):
        raise FileNotFoundError(f"{release_dir} is not a workflow release: it holds no "
                                "provenance sidecar (*.prov.json); the workflow seals "
                                "releases (snakemake --cores 2)")
    bad = _inconsistent(release_dir.resolve(), files)
    if bad:
        raise ReleaseError(f"refusing to seal {release_dir}: {len(bad)} file(s) do not match "
                           f"their provenance:\n  {_listing(bad)}")
    new = {p.relative_to(release_dir.resolve()).as_posix(): file_sha256(p) for p in files}
    old = read_manifest(release_dir) if is_finished(release_dir) else {}
    changes = _changes(old, new)
    if not changes:
        return SealResult(release_dir / MANIFEST, written=False)
    if not force:
        raise ReleaseError(f"{release_dir} does not match its MANIFEST in {len(changes)} "
                           f"file(s):\n  {_listing(changes)}\nRestore them, or re-seal on "
                           f"purpose: hapfid release {release_dir} --force")
    (release_dir / MANIFEST).write_text("".join(f"{d}  {r}\n" for r, d in sorted(new.items())))
    return SealResult(release_dir / MANIFEST, written=True, changes=changes)


@dataclass
class ReleaseDiff:
    """What differs between two releases.

    ``changed`` lists files whose content differs; ``metadata_only`` files whose bytes differ
    only in embedded metadata (provenance: creation time, commit, input paths) -- the same
    image pixels, the same table cells.

    Attributes
    ----------
    added : list of str
        Files only in the second release.
    removed : list of str
        Files only in the first release.
    changed : list of str
        Files whose content differs (pixels, table cells or bytes).
    metadata_only : list of str
        Files whose bytes differ only in embedded provenance.
    moved : dict
        For each changed table, the cells that moved: ``(row, column, old, new)``.
    tampered : list of str
        One line per file of either release that does not match its MANIFEST or its
        provenance (:func:`verify_release`): a release's own edits, before any comparison.

    """

    added: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    changed: list[str] = field(default_factory=list)
    metadata_only: list[str] = field(default_factory=list)
    #: table path -> list of (row, column, old, new) for numbers that moved
    moved: dict[str, list[tuple[int, str, str, str]]] = field(default_factory=dict)
    tampered: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        """True when no file was added, removed, changed in content or tampered with."""
        return not (self.added or self.removed or self.changed or self.tampered)

    def format(self) -> str:
        """Human-readable summary."""
        out = [f"TAMPERED: {line}" for line in self.tampered]
        for title, items in (("added", self.added), ("removed", self.removed),
                             ("changed", self.changed)):
            out += [f"{title}: {p}" for p in items]
        for table, cells in self.moved.items():
            out.append(f"numbers moved in {table} ({len(cells)} cells):")
            out += [f"  row {r} {c}: {a} -> {b}" for r, c, a, b in cells[:20]]
            if len(cells) > 20:
                out.append(f"  ... and {len(cells) - 20} more")
        if self.metadata_only:
            out.append(f"{len(self.metadata_only)} file(s) differ only in embedded metadata "
                       "(provenance), not in content")
        if self.identical:
            out.insert(0, "identical content: every figure, table and data file is the same")
        return "\n".join(out)


def diff_releases(release_a: str | Path, release_b: str | Path, rtol: float = 0.0,
                  atol: float = 0.0) -> ReleaseDiff:
    """Compare two sealed releases: each against its MANIFEST, then one against the other.

    Each release is first verified (:func:`verify_release`): a file edited, missing, added or
    swapped in since sealing is named in ``tampered``. The releases are then compared by
    MANIFEST hash, and by content where hashes differ. Content means the decoded pixels of a
    PNG (its PDF twin follows it), the cells of a parquet or CSV table, the bytes of anything
    else. Provenance sidecars are not compared with each other (they differ in their creation
    time); the files they describe are.

    Parameters
    ----------
    release_a : str or Path
        The first finished release directory.
    release_b : str or Path
        The second finished release directory.
    rtol : float, optional
        Relative tolerance under which table numbers count as equal.
    atol : float, optional
        Absolute tolerance beside it (``math.isclose``), for quantities that are themselves
        at rounding level (a certificate's gap, a near-zero error).

    """
    a_dir, b_dir = Path(release_a), Path(release_b)
    a, b = read_manifest(a_dir), read_manifest(b_dir)
    tampered = [line for folder in (a_dir, b_dir)
                for line in verify_release(folder).lines(str(folder))]
    keys_a = {k for k in a if not k.endswith(".prov.json")}
    keys_b = {k for k in b if not k.endswith(".prov.json")}
    diff = ReleaseDiff(added=sorted(keys_b - keys_a), removed=sorted(keys_a - keys_b),
                       tampered=tampered)
    differing = sorted(k for k in keys_a & keys_b if a[k] != b[k])
    for rel in differing:
        moved = _moved_cells(a_dir / rel, b_dir / rel, rtol, atol)
        if moved:
            diff.moved[rel] = moved
        same = _same_content(a_dir, b_dir, rel, differing) if moved is None else not moved
        (diff.metadata_only if same else diff.changed).append(rel)
    return diff


def _same_content(a_dir: Path, b_dir: Path, rel: str, differing: list[str]) -> bool:
    if rel.endswith(".png"):
        from PIL import Image

        with Image.open(a_dir / rel) as ia, Image.open(b_dir / rel) as ib:
            return ia.size == ib.size and ia.mode == ib.mode and ia.tobytes() == ib.tobytes()
    if rel.endswith(".pdf"):  # a PDF is the same figure as its PNG twin
        twin = rel.removesuffix(".pdf") + ".png"
        return twin not in differing or _same_content(a_dir, b_dir, twin, differing)
    return False


def _moved_cells(old: Path, new: Path, rtol: float,
                 atol: float = 0.0) -> list[tuple[int, str, str, str]] | None:
    """Cells that differ between two tables (CSV or parquet); ``None`` for other files."""
    if old.suffix == ".csv":
        with open(old, newline="") as fa, open(new, newline="") as fb:
            rows_a, rows_b = list(csv.DictReader(fa)), list(csv.DictReader(fb))
    elif old.suffix == ".parquet":
        import pyarrow.parquet as pq

        rows_a, rows_b = (
            [{k: str(v) for k, v in r.items()} for r in pq.read_table(p).to_pylist()]
            for p in (old, new)
        )
    else:
        return None
    return _moved_numbers(rows_a, rows_b, rtol, atol)


def _moved_numbers(rows_a: list[dict[str, str]], rows_b: list[dict[str, str]],
                   rtol: float, atol: float = 0.0) -> list[tuple[int, str, str, str]]:
    moved = []
    for i, (ra, rb) in enumerate(zip(rows_a, rows_b, strict=False)):
        for col in ra:
            va, vb = ra.get(col, ""), rb.get(col, "")
            if va == vb:
                continue
            try:
                fa_, fb_ = float(va), float(vb)
            except ValueError:
                moved.append((i, col, va, vb))
                continue
            if not math.isclose(fa_, fb_, rel_tol=rtol, abs_tol=atol):
                moved.append((i, col, va, vb))
    if len(rows_a) != len(rows_b):
        moved.append((min(len(rows_a), len(rows_b)), "(rows)", str(len(rows_a)),
                      str(len(rows_b))))
    return moved
