"""Import a lab's existing logs (CSV, MATLAB ``.mat``, ROS bags) as validated capture files.

A log from a lab's own logger becomes a capture like one from ``hapfid capture``: the
:data:`~hapfid.capture.logs.COLUMNS` in SI units, the scene it rendered, and a provenance
record naming the source file (and its sha256), the column mapping and the units. It is
validated exactly as :func:`hapfid.read_capture` validates every capture (finite values,
increasing time, samples at the claimed period, no lost samples unless allowed); what that
refuses is refused here, with the source file and its column named.

Mapping (capture field <- source column)
----------------------------------------
``time`` (required), ``position`` (required), ``force`` (the exogenous force f_k, required),
``command`` (the rendered force u_k, required; a number such as ``0`` for a display that
rendered nothing), ``seq`` and ``flags`` (optional). The capture's column names
(``time_s``, ``position_m``, ``force_exogenous_N``, ``force_command_N``) are accepted too.

In a CSV file a source column is a header name. In a ``.mat`` file it is a variable
(``t``), a field of a struct (``log.t``, nested as deep as needed) or a column of a matrix in
MATLAB's own 1-based syntax (``data(:,2)``). In a ROS bag (ROS 1 ``.bag``, a ROS 2 folder or
its ``.db3`` / ``.mcap`` file; the optional extra ``hapfid[rosbag]``) it is a topic and a field
path, ``/joint_states.position[0]``, and ``time`` is not mapped: it comes from the messages'
header stamps or the bag's receive times, and the topics are joined on them
(:mod:`hapfid.capture.rosbag`).

Units (``time=ms,position=mm``)
-------------------------------
time: ``s``, ``ms``, ``us``; position: ``m``, ``cm``, ``mm``, ``um``, ``in``; forces: ``N``,
``mN``, ``kN``, ``lbf``; or any number, the factor to SI (``position=2.1e-5`` for encoder
counts of 21 um). Default: SI.

Timing: row ``k`` must pair the position sampled at ``t_k`` with the forces held over
``[t_k, t_{k+1})`` (:mod:`hapfid.capture.logs`); a logger that stores the force computed
*from* ``x_k`` on the next row is off by one sample, which no validation can detect.
"""

from __future__ import annotations

import math
import os
import re
import socket
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import CaptureError
from ..provenance import file_sha256, package_versions, provenance_record
from ..scene import Scene, load_scene
from .layout import check_run_name

__all__ = ["FIELDS", "UNITS", "import_log", "parse_pairs"]

#: Mapping key -> (capture column, unit kind, required).
FIELDS: dict[str, tuple[str, str, bool]] = {
    "time": ("time_s", "time", True),
    "position": ("position_m", "length", True),
    "force": ("force_exogenous_N", "force", True),
    "command": ("force_command_N", "force", True),
    "seq": ("seq", "count", False),
    "flags": ("flags", "count", False),
}
_ALIASES = {column: key for key, (column, _, _) in FIELDS.items()}
#: Unit kind -> unit name -> factor to SI.
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3, "lbf": 4.4482216152605},
    "count": {"1": 1.0},
}
_MATRIX_COLUMN = re.compile(
    r"^(?P<name>[A-Za-z]\w*(?:\.[A-Za-z]\w*)*)\(\s*:\s*,\s*(?P<col>\d+)\s*\)$"
)


def parse_pairs(text: str, what: str = "--map") -> dict[str, str]:
    """Parse ``key=value,key=value`` (the CLI's ``--map`` and ``--units``).

    Parameters
    ----------
    text : str
        The option's value. A comma inside parentheses (``data(:,2)``) does not split.
    what : str
        The option's name, for messages.

    Returns
    -------
    dict
        key -> value, in the order given.

    Raises
    ------
    CaptureError
        On an item without ``=`` or a key given twice.
    """
    items, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += ch == "("
        depth -= ch == ")"
        if ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    out: dict[str, str] = {}
    for item in (s.strip() for s in items):
        if not item:
            continue
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise CaptureError(f"{what}: {item!r} is not key=value (e.g. {what} time=t,position=x)")
        key = key.strip()
        if key in out:
            raise CaptureError(f"{what}: {key} is given twice")
        out[key] = value.strip()
    return out


def _normalize(mapping: Mapping[str, str], units: Mapping[str, str], bag: bool = False
               ) -> tuple[dict[str, str], dict[str, float], dict[str, str]]:
    fields: dict[str, str] = {}
    for key, source in mapping.items():
        name = _ALIASES.get(key, key)
        if name not in FIELDS:
            raise CaptureError(
                f"mapping: unknown field {key!r} (known: {', '.join(FIELDS)}; e.g. "
                "time=t,position=x,force=f,command=u)"
            )
        fields[name] = str(source)
    missing = [k for k, (_, _, required) in FIELDS.items()
               if required and k not in fields and not (bag and k == "time")]
    if missing:
        raise CaptureError(
            f"mapping: field(s) {missing} not mapped; give each its source column "
            "(command=0 if the display rendered no force)"
        )
    factors: dict[str, float] = {}
    unit_names: dict[str, str] = {}
    for key, unit in units.items():
        name = _ALIASES.get(key, key)
        if name not in FIELDS or FIELDS[name][1] == "count":
            raise CaptureError(f"units: no unit for {key!r} (units apply to time, position, "
                               "force, command)")
        kind = FIELDS[name][1]
        if bag and kind == "time":
            raise CaptureError("units: a ROS bag's time is in its stamps (ns); no time unit")
        known = UNITS[kind]
        if unit in known:
            factors[name] = known[unit]
        else:
            try:
                factors[name] = float(unit)
            except ValueError:
                raise CaptureError(
                    f"units: {key}={unit!r} is not a {kind} unit (known: "
                    f"{', '.join(known)}, or a number: the factor to SI)"
                ) from None
            if not (math.isfinite(factors[name]) and factors[name] != 0):
                raise CaptureError(f"units: {key}={unit}: a factor must be finite and nonzero")
        unit_names[name] = unit
    for name, (_, kind, _) in FIELDS.items():
        if kind != "count":
            factors.setdefault(name, 1.0)
            unit_names.setdefault(name, next(iter(UNITS[kind])))
    return fields, factors, unit_names


def _constant(source: str) -> float | None:
    try:
        value = float(source)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _read_csv(path: Path, wanted: dict[str, str]) -> dict[str, np.ndarray]:
    import pandas as pd

    try:
        table = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise CaptureError(f"{path}: not a readable CSV file ({exc})") from exc
    table.columns = [str(c).strip() for c in table.columns]
    out = {}
    for key, source in wanted.items():
        if source not in table.columns:
            raise CaptureError(
                f"{path}: no column {source!r} (mapped to {key}); the file's columns are "
                f"{list(table.columns)}"
            )
        values = pd.to_numeric(table[source], errors="coerce")
        bad = np.flatnonzero(values.isna().to_numpy() & table[source].notna().to_numpy())
        if bad.size:
            raise CaptureError(
                f"{path}: column {source!r} (mapped to {key}) has {bad.size} non-numeric "
                f"value(s), first {table[source].iloc[bad[0]]!r} at data row {bad[0] + 1}"
            )
        out[key] = values.to_numpy(dtype=float)
    return out


def _mat_lookup(data: Mapping[str, Any], source: str, path: Path, key: str) -> np.ndarray:
    match = _MATRIX_COLUMN.match(source)
    name, col = (match["name"], int(match["col"])) if match else (source, None)
    node: Any = data
    walked = []
    for part in name.split("."):
        walked.append(part)
        if isinstance(node, Mapping):
            if part not in node:
                where = ".".join(walked[:-1]) or "the file"
                known = sorted(k for k in node if not str(k).startswith("__"))
                raise CaptureError(
                    f"{path}: no variable or field {'.'.join(walked)!r} (mapped to {key}); "
                    f"{where} has {known}"
                )
            node = node[part]
        elif isinstance(node, np.ndarray) and node.dtype.names and part in node.dtype.names:
            node = node[part]
            while isinstance(node, np.ndarray) and node.dtype == object and node.size == 1:
                node = node.item()
        else:
            raise CaptureError(f"{path}: {'.'.join(walked[:-1])!r} is not a struct "
                               f"(mapped to {key} as {source!r})")
    if np.iscomplexobj(node):  # float() would drop the imaginary part silently
        raise CaptureError(f"{path}: {name!r} (mapped to {key}) is complex; a capture column "
                           "is real: map its real part (save real(...) in MATLAB)")
    try:
        array = np.asarray(node, dtype=float)
    except (TypeError, ValueError):
        raise CaptureError(f"{path}: {name!r} (mapped to {key}) is not numeric") from None
    if col is not None:
        if array.ndim != 2 or not 1 <= col <= array.shape[1]:
            raise CaptureError(
                f"{path}: {name}(:,{col}) (mapped to {key}): {name} has shape "
                f"{array.shape}; MATLAB columns count from 1"
            )
        return array[:, col - 1]
    if array.ndim == 2 and 1 in array.shape:
        array = array.ravel()
    if array.ndim != 1:
        raise CaptureError(
            f"{path}: {name!r} (mapped to {key}) has shape {array.shape}, not a vector; "
            f"pick a column with {name}(:,j)"
        )
    return array


def _read_mat(path: Path, wanted: dict[str, str]) -> dict[str, np.ndarray]:
    from scipy import io

    if path.stat().st_size == 0:
        raise CaptureError(f"{path}: the .mat file is empty (0 bytes): save the log again")
    try:
        data = io.loadmat(path, squeeze_me=True, simplify_cells=True)
    except NotImplementedError as exc:  # v7.3 files are HDF5
        raise CaptureError(
            f"{path}: a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7') and import that"
        ) from exc
    except (ValueError, OSError, TypeError, io.matlab.MatReadError) as exc:
        raise CaptureError(f"{path}: not a readable MATLAB .mat file ({exc}); is it truncated? "
                           "save the log again") from exc
    return {key: _mat_lookup(data, source, path, key) for key, source in wanted.items()}


def _resolve_scene(scene: Scene | str | Path, variant: str | None) -> tuple[Scene, str | None]:
    if isinstance(scene, Scene):
        return (scene.variant(variant) if variant else scene), None
    base = load_scene(scene)
    if variant:
        names = [v.name for _, v in base.variants()]
        name = variant if variant in names else f"{base.name}-{variant}"
        return base.variant(name), str(scene)
    return base, str(scene)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "log"


def import_log(
    path: str | Path,
    scene: Scene | str | Path,
    mapping: Mapping[str, str],
    units: Mapping[str, str] | None = None,
    out_dir: str | Path | None = None,
    *,
    variant: str | None = None,
    run: str | None = None,
    sample_period_s: float | None = None,
    allow_gaps: bool = False,
    join: str = "exact",
    root: str | Path | None = None,
) -> Path:
    """Import a CSV, MATLAB or ROS bag log as a validated capture parquet file.

    Parameters
    ----------
    path : str or Path
        The log: ``.csv`` (a header row of column names), ``.mat`` (MATLAB v4-v7), or a ROS
        bag (``.bag``; a ROS 2 bag folder, ``.db3`` or ``.mcap``; needs ``hapfid[rosbag]``).
    scene : Scene, str or Path
        The scene the log's display rendered (a scene file is also hashed into the record).
    mapping : mapping
        Capture field -> source column (see the module docstring), e.g.
        ``{"time": "t", "position": "x", "force": "f", "command": "u"}``; for a bag
        ``{"position": "/joint_states.position[0]", "force": "/wrench.wrench.force.x", ...}``
        (``time``: unmapped, ``header`` or ``receive``; :mod:`hapfid.capture.rosbag`).
    units : mapping, optional
        Field -> unit or factor to SI, e.g. ``{"time": "ms", "position": "mm"}`` (default SI).
    out_dir : str or Path, optional
        Where to write (default ``{root}/data/captures/{scene name}``).
    variant : str, optional
        The scene's variant (name or id), when ``scene`` has variants.
    run : str, optional
        Run name (default ``import-{file stem}``); the file is ``{out_dir}/{run}.parquet``
        and is never overwritten.
    sample_period_s : float, optional
        The log's sample period (default: the scene's ``render.sample_period_s``); it must be
        the scene's within the clock tolerance
        (:func:`~hapfid.capture.logs.check_sample_period`), since the period is part of the
        condition.
    allow_gaps : bool
        Accept lost samples (a time step of several periods), as ``read_capture`` does.
    join : {"exact", "nearest"}
        A bag's topics joined on exact stamps or the nearest within half a sample period.
    root : str or Path, optional
        The project folder of the default ``out_dir`` (default: the current folder;
        :mod:`hapfid.project`).

    Returns
    -------
    Path
        The capture written.

    Raises
    ------
    CaptureError
        If the file cannot be read, a mapped column is missing or not numeric, a unit is
        unknown, the sample period is not the scene's, or the capture validation refuses the
        data (the message names the source file, the mapping and the problem); nothing is
        left behind.
    SceneError
        If the scene is invalid.
    """
    import pandas as pd

    from .. import Capture, read_capture, write_capture
    from ..provenance import creation_time
    from .logs import CAPTURE_FORMAT, check_sample_period
    from .record import CAPTURE_DIR
    from .rosbag import bag_files, bag_sha256, is_bag, read_bag

    path = Path(path)
    bag = is_bag(path)
    if path.is_dir() and not bag:
        raise CaptureError(f"{path}: a folder, not a log; a ROS 2 bag folder holds a "
                           "metadata.yaml (import a .csv, .mat, .bag, .db3 or .mcap file)")
    if not (path.is_file() or bag and path.is_dir()):
        raise CaptureError(f"{path}: log file not found")
    try:
        fields, factors, unit_names = _normalize(mapping, units or {}, bag=bag)
    except CaptureError as exc:
        raise CaptureError(f"{path}: {exc}") from None
    if join != "exact" and not bag:
        raise CaptureError(f"{path}: join={join!r} joins the topics of a ROS bag; a "
                           f"{path.suffix or 'table'} file has one table")
    the_scene, scene_file = _resolve_scene(scene, variant)
    T = float(the_scene.sample_period_s if sample_period_s is None else sample_period_s)
    if not (T > 0 and math.isfinite(T)):
        raise CaptureError(f"sample_period_s = {T}: give the log's sample period in s (> 0)")
    check_sample_period(T, the_scene, f"{path}: --sample-period")  # bound to the scene
    constants = {k: _constant(v) for k, v in fields.items() if k in ("command", "flags")}
    constants = {k: v for k, v in constants.items() if v is not None}
    wanted = {k: v for k, v in fields.items() if k not in constants}
    kind = path.suffix.lower()
    bag_info = None
    if bag:
        time_source = wanted.pop("time", None)
        raw, bag_info = read_bag(path, wanted, sample_period_s=T, time=time_source, join=join,
                                 allow_gaps=allow_gaps)
        kind = bag_info["storage"]
        fields.setdefault("time", bag_info["time"])
    elif kind == ".csv":
        raw = _read_csv(path, wanted)
    elif kind == ".mat":
        raw = _read_mat(path, wanted)
    else:
        raise CaptureError(f"{path}: unknown log format {path.suffix!r}; import .csv, .mat or "
                           "a ROS bag (.bag, .db3, .mcap or a ROS 2 bag folder)")
    lengths = {k: v.size for k, v in raw.items()}
    if len(set(lengths.values())) > 1:
        raise CaptureError(f"{path}: the mapped columns differ in length {lengths}; map "
                           "columns of one table")
    n = next(iter(lengths.values()))
    if n < 2:  # one row has no sample period to check, no spectrum to estimate
        raise CaptureError(f"{path}: {n} sample(s); a capture needs at least 2 rows")
    for key in ("time", "position", "force", "command"):
        bad = np.flatnonzero(~np.isfinite(raw[key])) if key in raw else np.zeros(0, int)
        if bad.size:
            raise CaptureError(
                f"{path}: column {fields[key]!r} (mapped to {FIELDS[key][0]}) has {bad.size} "
                f"NaN/inf value(s), first at data row {bad[0] + 1}; a capture holds finite "
                "samples only (read_capture refuses them): drop or repair those rows"
            )

    t = raw["time"] * factors["time"]
    t_rel = t - t[0]
    if "seq" in raw:
        seq_raw = raw["seq"]
        if not np.all(np.isfinite(seq_raw)) or np.any(seq_raw != np.round(seq_raw)):
            raise CaptureError(f"{path}: column {fields['seq']!r} (mapped to seq) is not whole "
                               "numbers")
        seq = seq_raw - seq_raw[0]
    else:
        # The sample number from the time stamps (a step of two periods is a lost sample),
        # once the log's typical step is known to be the sample period.
        steps = np.diff(t_rel)
        typical = float(np.median(steps)) if steps.size else T
        if steps.size and not abs(typical - T) <= 0.25 * T:
            where = (f"the bag's {bag_info['reference_topic']} stamps" if bag_info else
                     f"{fields['time']!r} in {unit_names['time']}")
            hint = "" if bag_info else "check the time unit (--units time=ms) or "
            raise CaptureError(
                f"{path}: the log's median time step is {typical:.6g} s ({where}) but the "
                f"sample period is {T} s; {hint}give the log's sample period (--sample-period)"
            )
        seq = np.round(t_rel / T)
    if np.any(seq < 0) or np.any(seq >= 2**32):
        bad = int(np.argmax((seq < 0) | (seq >= 2**32)))
        raise CaptureError(
            f"{path}: the sample number goes {'backwards' if seq[bad] < 0 else 'out of range'} "
            f"at data row {bad + 1} (time {raw['time'][bad]!r}); sort the log by time"
        )

    def column(key: str) -> np.ndarray:
        if key in constants:
            return np.full(n, constants[key])
        return raw[key] * factors.get(key, 1.0)

    flags = column("flags") if "flags" in fields else np.zeros(n)
    if not np.all(np.isfinite(flags)) or np.any((flags < 0) | (flags > 0xFF) |
                                                (flags != np.round(flags))):
        raise CaptureError(f"{path}: column {fields.get('flags')!r} (mapped to flags) must be "
                           "whole numbers 0-255 (the device's flag bits 0-7)")
    data = pd.DataFrame({
        "time_s": t_rel,
        "seq": seq.astype(np.uint32),
        "position_m": column("position"),
        "force_exogenous_N": column("force"),
        "force_command_N": column("command"),
        "flags": flags.astype(np.uint16),
    })
    digest = bag_sha256(path) if bag else file_sha256(path)
    imported = {
        "file": path.name,
        "path": str(path),
        "sha256": digest,
        "format": kind.lstrip("."),
        "mapping": {FIELDS[k][0]: v for k, v in fields.items()},
        "units": {FIELDS[k][0]: v for k, v in unit_names.items()},
        "rows": n,
    }
    if bag_info is not None:
        imported["bag"] = bag_info
    info = {
        "format": CAPTURE_FORMAT,
        "source": "device",
        "device": {"imported": True, "firmware": None, "logger": path.name},
        "import": imported,
        "sample_period_s": T,
        "scene_name": the_scene.name,
        "scene_sha256": the_scene.sha256(),
        "scene": the_scene.to_dict(),
        "seed": None,
        "run": None,
        "host": socket.gethostname(),
        "start_time": None,
        "imported_at": creation_time(),
        "package_version": package_versions()["hapfid"],
        "complete": True,
    }
    folder = (Path(out_dir) if out_dir is not None
              else Path(root if root is not None else "", CAPTURE_DIR, the_scene.name))
    run = run or f"import-{_slug(path.stem)}"
    try:
        check_run_name(run)  # sim<N> belongs to the workflow's simulator
    except ValueError as exc:
        raise CaptureError(f"{path}: {exc}") from None
    info["run"] = run
    target = folder / f"{run}.parquet"
    if target.exists():
        raise CaptureError(f"{target}: a capture already exists there; captures are never "
                           "overwritten (give another run name or move the old file away)")
    inputs: dict[str, str | Path | list[str | Path]] = {
        "log": list(bag_files(path)) if bag and path.is_dir() else path}
    if scene_file:
        inputs["scene"] = scene_file
    record = provenance_record(
        rule="hapfid import", inputs=inputs,
        params={"mapping": imported["mapping"], "units": imported["units"],
                "sample_period_s": T, "allow_gaps": allow_gaps, "variant": variant,
                **({"join": join} if bag else {})},
        extra={"capture": info},
    )
    capture = Capture(data=data, metadata=record)
    folder.mkdir(parents=True, exist_ok=True)
    staging = folder / f".{run}.importing.parquet"
    staging.unlink(missing_ok=True)
    try:
        write_capture(capture, staging)  # (which itself refuses non-finite samples)
        read_capture(staging, allow_gaps=allow_gaps)
    except CaptureError as exc:
        staging.unlink(missing_ok=True)
        described = ", ".join(f"{FIELDS[k][0]} <- {v!r}" for k, v in fields.items())
        if "seq" not in fields:
            described += ", seq <- time / sample period"
        reason = str(exc).replace(f"{staging}: ", "").replace(str(staging), "the capture")
        raise CaptureError(
            f"{path}: refused by the capture validation: {reason} [mapping: {described}; "
            f"units: {', '.join(f'{k}={v}' for k, v in unit_names.items())}; sample period "
            f"{T} s]"
        ) from exc
    try:
        os.link(staging, target)
    except FileExistsError:
        raise CaptureError(f"{target}: a capture already exists there; captures are never "
                           "overwritten") from None
    finally:
        staging.unlink(missing_ok=True)
    return target
