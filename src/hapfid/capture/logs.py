"""Capture logs: one parquet file per run, one row per sample, that lose nothing.

Columns (one row per sample ``k``; units in each field's metadata)
------------------------------------------------------------------
``time_s`` (float64, s)
    ``t_k``: ``k T`` for the simulator; for a device, its own timestamp relative to the
    first frame of the run.
``seq`` (uint32)
    Sample number ``k`` (a device's 16-bit wire counter, unwrapped by the host). A step
    larger than one is a gap: frames were lost.
``position_m`` (float64, m)
    The measured position ``x_k``, sampled at ``t_k`` (after any sensor effect: noise,
    quantization).
``force_exogenous_N`` (float64, N)
    The excitation ``f_k``, applied by the motor through the zero-order hold over
    ``[t_k, t_{k+1})`` (as in the paper's experiments, section 6).
``force_command_N`` (float64, N)
    The rendered force ``u_k`` on the device (the virtual environment's reaction, so
    ``-K x`` for a spring), computed at tick ``k`` from samples ``<= k`` and applied through
    the same hold over ``[t_k, t_{k+1})``.
``flags`` (uint16)
    Bit field, see ``FLAG_*``. Bits 0-7 come from the device (or simulator), 8-15 from the
    host.

Timing convention
-----------------
The device obeys ``m x'' + b x' = f(t) + u(t)`` with ``f(t) = f_k`` and ``u(t) = u_k`` on
``[t_k, t_{k+1})``, and the row ``k`` pairs the position *at* ``t_k`` with the forces that
*start* at ``t_k``. With this convention the loop is exactly the hybrid model of the
Appendix with the exogenous force held, ``closed_loop_impedance(scene, w, "hybrid",
human_force="held")``: ``X(z) = G_zoh(z) (F(z) + U(z))`` and ``U(z) = -C(z) X(z)``. An
estimator must pair ``force_exogenous_N[k]`` with ``position_m[k]`` (not ``k + 1``).

Crash safety
------------
A device run is journalled twice while it is recorded, both append-only:

* ``{run}.parquet.wire.partial``, the **wire journal**: every byte received from the port,
  handed to the kernel (``os.write`` on an ``O_APPEND`` descriptor) as soon as it is read,
  before it is parsed. Bytes handed to the kernel survive the process: a ``kill -9`` loses
  nothing the host had read (only a chunk between ``read`` and ``write``, microseconds).
* ``{run}.parquet.partial``, the **frames journal**: an Arrow IPC *stream* of the parsed
  rows, one record batch per flush (at least every 0.25 s), with the run's metadata in its
  header.

Both are fsynced at every flush (every ``flush_interval_s``, 0.25 s by default): that
cadence matters only for a power loss or kernel crash, which can lose at most the last
0.25 s. On recovery (:func:`read_capture` or :func:`finalize_partial` of a ``.partial``) the
wire journal is replayed through a fresh :class:`~hapfid.capture.protocol.FrameParser`; the
frames journal must be a prefix of the replay (else the file is refused: the journals
disagree), and the replay's rows are the capture. A frames journal is never truncated
silently: a torn last batch (a killed writer) is reported, and a corrupted batch with
readable data after it is refused (or, with a wire journal, recovered from it, loudly).
Closing the writer converts the run to parquet (row groups of ``ROW_GROUP_S`` seconds) and
moves it into place with a hard link, which fails rather than replace an existing capture,
so captures are never overwritten. (Parquet itself is only readable once its footer is
written, which is why it is not the journal format.)

Metadata
--------
The file metadata holds, under :data:`hapfid.provenance.PARQUET_KEY`, a provenance record
(:func:`hapfid.provenance.provenance_record`) whose ``"capture"`` entry records the run:
``source`` (``"simulator"``, ``"device"`` or ``"emulator"``), ``sample_period_s``, the scene
mapping and its hash, ``seed``, ``run``, ``host``, ``start_time``, ``package_version``, the
simulator or device/firmware/emulator description, and the link statistics.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..exceptions import CaptureError, HapfidError, JournalWarning
from ..provenance import PARQUET_KEY
from ..scene import Scene
from ..validation import check_structure, short_repr

__all__ = [
    "CAPTURE_FORMAT",
    "COLUMNS",
    "FLAG_DEVICE_FAULT",
    "FLAG_GAP_BEFORE",
    "FLAG_RESYNC_BEFORE",
    "FLAG_SATURATED",
    "FLAG_SEQ_RESET",
    "PARTIAL_SUFFIX",
    "PERIOD_RTOL",
    "WIRE_SUFFIX",
    "Capture",
    "CaptureError",
    "CaptureWriter",
    "capture_schema",
    "check_scene_binding",
    "check_same_scene",
    "check_sample_period",
    "finalize_partial",
    "read_capture",
    "wire_journal_path",
    "write_capture",
]

CAPTURE_FORMAT = "hapfid.capture/1"
PARTIAL_SUFFIX = ".partial"
#: The wire journal of ``{run}.parquet.partial`` is ``{run}.parquet.wire.partial``.
WIRE_SUFFIX = ".wire" + PARTIAL_SUFFIX
#: Mode of capture files: readable by everyone (the umask still applies).
FILE_MODE = 0o644
#: Rows per parquet row group, in seconds of capture.
ROW_GROUP_S = 10.0
#: Clock tolerance of the sample-period binding: a capture's period may differ from its scene's
#: by this fraction (the whole-run spacing check's 0.1 %), or by half a microsecond (an info
#: frame's resolution), whichever is larger (decision 0167).
PERIOD_RTOL = 1e-3
PERIOD_ATOL_S = 0.5e-6

#: Device/simulator bit: the actuator command was clipped (saturation).
FLAG_SATURATED = 1 << 0
#: Device bit: the firmware reports a fault (encoder, amplifier) at this sample.
FLAG_DEVICE_FAULT = 1 << 1
#: Host bit: one or more frames were lost just before this one (``seq`` jumps).
FLAG_GAP_BEFORE = 1 << 8
#: Host bit: bytes that were not a valid frame were discarded just before this one.
FLAG_RESYNC_BEFORE = 1 << 9
#: Host bit: the device restarted its sequence here (the host continued it by one sample).
FLAG_SEQ_RESET = 1 << 10

#: name -> (arrow type, unit, description)
COLUMNS: dict[str, tuple[pa.DataType, str, str]] = {
    "time_s": (pa.float64(), "s", "sample time t_k"),
    "seq": (pa.uint32(), "1", "sample number k (unwrapped); steps > 1 are lost frames"),
    "position_m": (pa.float64(), "m", "measured position x_k, sampled at t_k"),
    "force_exogenous_N": (pa.float64(), "N", "excitation f_k, held over [t_k, t_k+1)"),
    "force_command_N": (pa.float64(), "N", "rendered force u_k on the device, held likewise"),
    "flags": (pa.uint16(), "1", "bit field: see hapfid.capture.logs.FLAG_*"),
}
_FLOATS = ("time_s", "position_m", "force_exogenous_N", "force_command_N")
_REQUIRED_INFO = ("source", "sample_period_s", "scene")


@dataclass(frozen=True)
class Capture:
    """One run: the samples and what made them.

    Attributes
    ----------
    data : pandas.DataFrame
        The :data:`COLUMNS`, one row per sample.
    metadata : dict
        The provenance record; ``metadata["capture"]`` describes the run.
    path : Path or None
        Where it was read from (``None`` for a fresh simulation).

    """

    data: pd.DataFrame
    metadata: dict[str, Any]
    path: Path | None = None

    @property
    def info(self) -> dict[str, Any]:
        """The run's description (``metadata["capture"]``)."""
        return self.metadata["capture"]

    @property
    def sample_period_s(self) -> float:
        """The sample period T the run claims (and :func:`read_capture` checked)."""
        return float(self.info["sample_period_s"])

    @property
    def source(self) -> str:
        """``"simulator"``, ``"device"`` or ``"emulator"`` (the device emulator's runs)."""
        return str(self.info["source"])

    @property
    def scene(self) -> Scene:
        """The scene the run was made with, re-validated."""
        return Scene.from_dict(self.info["scene"], source=f"{self.path or '<capture>'} [scene]")

    def __len__(self) -> int:
        return len(self.data)

    def column(self, name: str) -> np.ndarray:
        """One column as a numpy array.

        Parameters
        ----------
        name : str
            A column of :data:`COLUMNS` (``"position_m"``, ``"force_exogenous_N"``, ...).

        """
        return self.data[name].to_numpy()


def capture_schema(metadata: Mapping[str, Any]) -> pa.Schema:
    """The arrow schema of a capture: typed fields with units, the record in the metadata.

    Parameters
    ----------
    metadata : mapping
        The capture's metadata (provenance record, run description), stored as JSON under the
        schema's metadata keys.

    """
    fields = [
        pa.field(name, typ, nullable=False, metadata={"unit": unit, "description": desc})
        for name, (typ, unit, desc) in COLUMNS.items()
    ]
    # Key order is kept: a scene's effects are ordered (their order is the signal order).
    return pa.schema(fields, metadata={PARQUET_KEY: json.dumps(metadata)})


def _table(data: Mapping[str, Any], schema: pa.Schema) -> pa.Table:
    arrays = [pa.array(np.asarray(data[f.name]), type=f.type) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema)


def _rows_per_group(metadata: Mapping[str, Any]) -> int:
    return max(1, round(ROW_GROUP_S / float(metadata["capture"]["sample_period_s"])))


def _exists_error(path: Path) -> CaptureError:
    return CaptureError(
        f"{path}: a capture already exists there; captures are never overwritten "
        "(choose a new run name or move the old file away)"
    )


def _place(tmp: Path, path: Path) -> None:
    """Move ``tmp`` to ``path`` atomically, refusing to replace an existing file."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise _exists_error(path) from None
    finally:
        tmp.unlink(missing_ok=True)


def _write_parquet(table: pa.Table, path: Path, metadata: Mapping[str, Any]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        raise _exists_error(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, FILE_MODE & ~umask)  # mkstemp makes 0600: a capture is for sharing
    try:
        pq.write_table(table, tmp, row_group_size=_rows_per_group(metadata))
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _place(Path(tmp), path)
    return path


def write_capture(
    capture: Capture, path: str | Path, provenance: Mapping[str, Any] | None = None
) -> Path:
    """Write a whole run to ``path`` (parquet), atomically and never over an existing file.

    Parameters
    ----------
    capture : Capture
        E.g. from :func:`hapfid.simulate`.
    path : str or Path
        Target ``.parquet`` file; its directory is created.
    provenance : mapping, optional
        A provenance record (e.g. of the workflow rule) to store instead of the capture's
        own; the run description ``capture.info`` is kept under ``"capture"``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    CaptureError
        If ``path`` exists, or a sample is NaN or infinite (a diverging, unstable display:
        ``hapfid margin SCENE`` tells why and what keeps it stable).

    """
    path = Path(path)
    _refuse_non_finite(capture.data, path)
    metadata = dict(provenance) if provenance is not None else dict(capture.metadata)
    metadata["capture"] = capture.info
    schema = capture_schema(metadata)
    return _write_parquet(_table(capture.data, schema), path, metadata)


def _refuse_non_finite(data: Any, path: Path) -> None:
    numeric = data.select_dtypes(include="number")
    bad = ~np.isfinite(numeric.to_numpy(dtype=float))
    if bad.any():
        columns = [c for c, col_bad in zip(numeric.columns, bad.any(axis=0), strict=True)
                   if col_bad]
        first = int(np.flatnonzero(bad.any(axis=1))[0])
        raise CaptureError(
            f"{path}: refusing to write a capture with {int(bad.any(axis=1).sum())} of "
            f"{len(data)} samples NaN or infinite (columns {columns}, from sample {first}): "
            "the display diverged. Check its stability with `hapfid margin SCENE` and make it "
            "stable (less delay, shorter sample period, more damping) before capturing"
        )


class CaptureWriter:
    """Stream a run to disk: journal to ``.partial``, flush every ``flush_interval_s``.

    Parameters
    ----------
    path : str or Path
        The final ``.parquet`` path; neither it nor its ``.partial`` may exist.
    metadata : mapping
        The provenance record with its ``"capture"`` entry.
    flush_interval_s : float
        Longest time buffered rows wait before they are appended and fsynced (default 0.25).
    wire : bool
        Also keep the wire journal ``{run}.parquet.wire.partial``: :meth:`write_wire` hands
        every received byte to the kernel at once (see "Crash safety" in the module).

    Examples
    --------
    >>> with CaptureWriter(path, record) as w:      # doctest: +SKIP
    ...     w.append(frames)                        # arrays keyed by column name
    ...     w.update_info(stats={"frames": n})      # recorded on finalize

    Leaving the ``with`` block normally finalizes the parquet; on an exception the
    ``.partial`` is flushed and kept (readable with :func:`read_capture`, finalized later
    with :func:`finalize_partial`).

    """

    def __init__(
        self, path: str | Path, metadata: Mapping[str, Any], flush_interval_s: float = 0.25,
        *, wire: bool = False,
    ) -> None:
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        if self.path.exists():
            raise _exists_error(self.path)
        self.metadata = dict(metadata)
        self.metadata["capture"] = dict(self.metadata["capture"])
        self.flush_interval_s = flush_interval_s
        self.schema = capture_schema(self.metadata)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._file = open(self.partial, "xb")  # noqa: SIM115 - closed in close()
        except FileExistsError:
            raise CaptureError(
                f"{self.partial}: an unfinished capture is in the way (read it with "
                "hapfid.read_capture, finalize it with hapfid.capture.logs.finalize_partial, "
                "or move it)"
            ) from None
        self._stream = pa.ipc.new_stream(self._file, self.schema)
        self._file.flush()  # the header (metadata) is on disk before the first byte arrives
        self._wire: int | None = None
        if wire:
            flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND
            try:
                self._wire = os.open(wire_journal_path(self.partial), flags, FILE_MODE)
            except FileExistsError:
                self._file.close()
                self.partial.unlink()
                raise CaptureError(
                    f"{wire_journal_path(self.partial)}: an unfinished wire journal is in the "
                    "way (finalize its run with hapfid.capture.logs.finalize_partial, or move it)"
                ) from None
        self._buffer: list[pa.Table] = []
        self._last_flush = time.monotonic()
        self.rows_written = 0
        self.closed = False

    def append(self, columns: Mapping[str, Any]) -> None:
        """Buffer rows (arrays keyed by column name); flush if the interval has passed.

        Parameters
        ----------
        columns : mapping of str to array_like
            Equal-length arrays keyed by column name (every column of :data:`COLUMNS`).

        """
        self._buffer.append(_table(columns, self.schema))
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def write_wire(self, data: bytes) -> None:
        """Hand received bytes to the kernel now (``os.write``, ``O_APPEND``), before parsing.

        Parameters
        ----------
        data : bytes
            Bytes as read from the port.

        """
        if self._wire is None:
            raise CaptureError(f"{self.partial}: this writer keeps no wire journal (wire=True)")
        view = memoryview(data)
        while view:
            view = view[os.write(self._wire, view) :]

    def flush(self) -> None:
        """Append the buffered rows to the journal as one batch; fsync both journals."""
        self._last_flush = time.monotonic()
        if self._wire is not None:
            os.fsync(self._wire)
        if not self._buffer:
            return
        table = pa.concat_tables(self._buffer).combine_chunks()
        self._buffer.clear()
        for batch in table.to_batches():
            self._stream.write_batch(batch)
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows_written += table.num_rows

    def update_info(self, **items: Any) -> None:
        """Add entries to the run description (e.g. link statistics) written on finalize.

        Parameters
        ----------
        **items : Any
            JSON-serializable entries merged into the run description.

        """
        self.metadata["capture"].update(items)

    def close(self, finalize: bool = True) -> Path:
        """Flush and close the journal; finalize it to parquet unless ``finalize`` is False.

        Returns the final parquet path, or the ``.partial`` path if not finalized.

        Parameters
        ----------
        finalize : bool, optional
            Convert the journal to parquet and move it into place (default); False leaves the
            readable ``.partial`` journal (an interrupted run).

        """
        if self.closed:
            return self.path if not self.partial.exists() else self.partial
        self.flush()
        self._stream.close()
        self._file.close()
        if self._wire is not None:
            os.close(self._wire)
            self._wire = None
        self.closed = True
        if not finalize:
            return self.partial
        return finalize_partial(self.partial, info=self.metadata["capture"])

    def __enter__(self) -> CaptureWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.close(finalize=exc_type is None)


def wire_journal_path(partial: str | Path) -> Path:
    """The wire journal beside a frames journal: ``{run}.parquet.wire.partial``.

    Parameters
    ----------
    partial : str or Path
        ``{run}.parquet.partial``.

    """
    partial = Path(partial)
    return partial.with_name(partial.name.removesuffix(PARTIAL_SUFFIX) + WIRE_SUFFIX)


def _read_stream(path: Path) -> tuple[pa.Table, dict[str, Any], dict[str, Any]]:
    """Every batch of a frames journal, and what was wrong with it (``problem``).

    A torn tail (the last batch cut short by a killed writer) is reported as
    ``{"torn_bytes": n}``; a batch that cannot be read although complete data follows it
    (corruption, not a crash) as ``{"corrupt_at": offset, "bytes_after": n}``.
    """
    raw = path.read_bytes()
    source = pa.BufferReader(raw)
    try:
        messages = pa.ipc.MessageReader.open_stream(source)
        schema = pa.ipc.read_schema(messages.read_next_message())
    except (pa.ArrowInvalid, OSError, StopIteration, TypeError) as exc:
        raise CaptureError(
            f"{path}: not a capture journal (no readable header: {short_repr(str(exc))})"
        ) from None
    metadata = _metadata(schema, path)
    batches, problem, good = [], {}, source.tell()
    while True:
        try:
            message = messages.read_next_message()
            batch = pa.ipc.read_record_batch(message, schema)
            batch.validate(full=True)
        except StopIteration:
            if source.tell() < len(raw) and good < len(raw):
                problem = _classify_tail(raw, good, schema)
            break
        except (pa.ArrowInvalid, OSError, ValueError, TypeError):
            problem = _classify_tail(raw, good, schema)
            break
        batches.append(batch)
        good = source.tell()
    table = pa.Table.from_batches(batches, schema=schema)
    return table, metadata, problem


def _classify_tail(raw: bytes, offset: int, schema: pa.Schema) -> dict[str, Any]:
    """Classify a journal's unreadable rest: corrupt if a readable batch follows, else torn."""
    end_of_stream = b"\xff\xff\xff\xff\x00\x00\x00\x00"
    if raw[offset:] == end_of_stream:
        return {}
    at = raw.find(b"\xff\xff\xff\xff", offset + 1)
    while at >= 0:
        try:
            source = pa.BufferReader(raw[at:])
            message = pa.ipc.MessageReader.open_stream(source).read_next_message()
            pa.ipc.read_record_batch(message, schema).validate(full=True)
        except (pa.ArrowInvalid, OSError, StopIteration, ValueError, TypeError):
            at = raw.find(b"\xff\xff\xff\xff", at + 1)
            continue
        return {"corrupt_at": offset, "bytes_after": len(raw) - offset}
    return {"torn_bytes": len(raw) - offset}


def _replay_wire(wire: Path, schema: pa.Schema,
                 info: Mapping[str, Any]) -> tuple[pa.Table, dict]:
    """The rows a fresh parser makes of a wire journal (as the recording kept them)."""
    from .protocol import FrameParser, run_rows

    parser = FrameParser(expected_period_us=round(float(info["sample_period_s"]) * 1e6))
    parts = []
    with open(wire, "rb") as f:
        while chunk := f.read(1 << 20):
            parts.append(parser.feed(chunk))
    parts.append(parser.finish())
    cols = {name: np.concatenate([p[name] for p in parts]) for name in COLUMNS}
    n = info.get("n_samples")
    if n is not None:
        cols = run_rows(cols, int(cols["seq"][0]) if len(cols["seq"]) else 0, int(n),
                        parser.stats)
    stats = dict(parser.stats.as_dict(), unaccounted_bytes=parser.stats.unaccounted_bytes())
    return _table(cols, schema), stats


def _recover(path: Path) -> tuple[pa.Table, dict[str, Any]]:
    """Read a ``.partial``: the frames journal, checked against and completed by the wire's.

    Never truncates silently: what was torn, corrupt or replayed is recorded under
    ``capture.journal`` and warned as :class:`~hapfid.exceptions.JournalWarning`.
    """
    table, metadata, problem = _read_stream(path)
    wire = wire_journal_path(path)
    info = metadata["capture"]
    journal: dict[str, Any] = {"frames_journal_rows": table.num_rows, **problem}
    if wire.is_file():
        replay, stats = _replay_wire(wire, table.schema, info)
        prefix = replay.slice(0, table.num_rows)
        if replay.num_rows < table.num_rows or not prefix.equals(table):
            raise CaptureError(
                f"{path}: the frames journal ({table.num_rows} rows) is not a prefix of its wire "
                f"journal {wire.name} ({replay.num_rows} rows): the journals disagree; keep both "
                "files and report it (nothing was finalized or removed)"
            )
        journal.update(wire_bytes=wire.stat().st_size, rows=replay.num_rows, link=stats)
        if replay.num_rows > table.num_rows or problem:
            warnings.warn(
                f"{path}: recovered {replay.num_rows} rows from the wire journal "
                f"({replay.num_rows - table.num_rows} beyond the frames journal"
                + (f"; frames journal: {problem}" if problem else "") + ")",
                JournalWarning, stacklevel=3,
            )
        table = replay
    elif "corrupt_at" in problem:
        raise CaptureError(
            f"{path}: journal corrupt at byte {problem['corrupt_at']} after row {table.num_rows}, "
            f"with {problem['bytes_after']} bytes of readable batches after it; refusing to "
            "truncate it (no wire journal to recover from: keep the file and report it)"
        )
    elif problem:
        warnings.warn(
            f"{path}: {problem['torn_bytes']} bytes of a torn last batch discarded (a killed "
            f"writer; no wire journal); {table.num_rows} rows kept",
            JournalWarning, stacklevel=3,
        )
    info["journal"] = journal
    return table, metadata


def finalize_partial(partial: str | Path, info: Mapping[str, Any] | None = None) -> Path:
    """Convert a ``.partial`` journal to its ``.parquet`` (no overwrite) and remove it.

    The wire journal beside it, if any, is replayed and checked first (see the module's
    "Crash safety"), and removed with it when every one of its bytes is in a row or a counted
    fault (else it is kept beside the capture, with a :class:`JournalWarning`).

    Parameters
    ----------
    partial : str or Path
        ``{run}.parquet.partial``.
    info : mapping, optional
        Replacement run description (the writer's, with its final statistics).

    Returns
    -------
    Path
        The finalized ``{run}.parquet``.

    Raises
    ------
    CaptureError
        If the journal is corrupt, or its journals disagree (nothing is removed then).

    """
    partial = Path(partial)
    if partial.suffix != PARTIAL_SUFFIX or partial.name.endswith(WIRE_SUFFIX):
        raise CaptureError(f"{partial}: not a frames journal ({{run}}.parquet{PARTIAL_SUFFIX})")
    table, metadata = _recover(partial)
    if info is not None:
        metadata["capture"] = {**dict(info), "journal": metadata["capture"]["journal"]}
    target = partial.with_suffix("")
    journal = metadata["capture"]["journal"]
    link = journal.get("link")
    # The wire journal goes only when its every byte is in a row or a counted fault: what
    # the parser did not account for stays on disk beside the capture (decision 0166).
    unaccounted = link["unaccounted_bytes"] if link else 0
    if unaccounted:
        journal["wire_kept"] = wire_journal_path(partial).name
    schema = capture_schema(metadata)
    _write_parquet(table.cast(schema), target, metadata)
    partial.unlink()
    if unaccounted:
        warnings.warn(f"{target}: {unaccounted} bytes of its wire journal are in no row nor "
                      f"counted fault; kept {wire_journal_path(partial)} (report it)",
                      JournalWarning, stacklevel=2)
    else:
        wire_journal_path(partial).unlink(missing_ok=True)
    return target


def _metadata(schema: pa.Schema, path: Path) -> dict[str, Any]:
    raw = (schema.metadata or {}).get(PARQUET_KEY.encode())
    if raw is None:
        raise CaptureError(
            f"{path}: no '{PARQUET_KEY}' entry in the file metadata; not a hapfid capture "
            "(write captures with hapfid.write_capture or the capture CLI)"
        )
    try:
        metadata = json.loads(raw)
    except RecursionError:
        raise CaptureError(f"{path}: metadata '{PARQUET_KEY}' is nested too deeply to be a "
                           "capture record (re-capture the run)") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise CaptureError(f"{path}: metadata '{PARQUET_KEY}' is not valid JSON: "
                           f"{short_repr(str(exc))}") from None
    if not isinstance(metadata, dict):
        raise CaptureError(f"{path}: metadata '{PARQUET_KEY}' is not a mapping")
    check_structure(metadata, f"{path}: metadata", CaptureError, finite=False)
    info = metadata.get("capture")
    if not isinstance(info, dict):
        raise CaptureError(f"{path}: metadata '{PARQUET_KEY}' has no 'capture' entry")
    for key in _REQUIRED_INFO:
        if key not in info:
            raise CaptureError(f"{path}: metadata capture.{key} is missing (re-capture the run)")
    _check_info(info, path)
    return metadata


def _check_info(info: Mapping[str, Any], path: Path) -> None:
    """The run description's types: the door for capture metadata."""
    T = info["sample_period_s"]
    if isinstance(T, bool) or not isinstance(T, int | float) or not (math.isfinite(T) and T > 0):
        raise CaptureError(
            f"{path}: metadata capture.sample_period_s = {short_repr(T)} is not a sample period "
            "(a finite number of seconds > 0; the device's info frame gives it)"
        )
    if info["source"] not in ("simulator", "device", "emulator"):
        raise CaptureError(f"{path}: metadata capture.source = {short_repr(info['source'])} is "
                           "not 'simulator', 'device' or 'emulator'")
    if not isinstance(info["scene"], dict):
        raise CaptureError(f"{path}: metadata capture.scene is {short_repr(info['scene'])}, "
                           "not a scene mapping (re-capture the run)")
    for key in ("scene_name", "scene_sha256"):
        if key in info and not isinstance(info[key], str):
            raise CaptureError(f"{path}: metadata capture.{key} = {short_repr(info[key])} is "
                               "not a string")


def _scene_of(info: Mapping[str, Any], where: str) -> Scene:
    """The scene recorded in a run description, its name and hash checked against it."""
    try:
        scene = Scene.from_dict(info["scene"], source=f"{where}: metadata capture.scene")
    except HapfidError as exc:
        raise CaptureError(f"{where}: its recorded scene is not a valid scene ({exc})") from None
    for key, value in (("scene_name", scene.name), ("scene_sha256", scene.sha256())):
        if key in info and info[key] != value:
            raise CaptureError(
                f"{where}: metadata capture.{key} = {short_repr(info[key])} does not match its "
                f"recorded scene ({short_repr(value)}): the metadata was edited; re-capture"
            )
    return scene


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        out = []
        for key in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        return out
    return [] if a == b else [f"{path} (capture {short_repr(a)}, scene {short_repr(b)})"]


def check_sample_period(period_s: float, scene: Scene, what: str) -> None:
    """Refuse a sample period that is not the scene's, within the clock tolerance.

    The tolerance is :data:`PERIOD_RTOL` of the scene's period or :data:`PERIOD_ATOL_S`,
    whichever is larger.

    Parameters
    ----------
    period_s : float
        The period a capture, a log or a device claims, in s.
    scene : Scene
        The scene it is bound to (its ``render.sample_period_s``).
    what : str
        Names the claim and its source in the message (``"path: metadata
        capture.sample_period_s"``).

    Raises
    ------
    CaptureError
        Naming both periods, the tolerance and the fix.

    """
    T = scene.sample_period_s
    if abs(period_s - T) > max(PERIOD_RTOL * T, PERIOD_ATOL_S):
        raise CaptureError(
            f"{what} = {period_s:.9g} s is not the sample period of scene {scene.name!r} "
            f"(render.sample_period_s = {T:.9g} s, clock tolerance {PERIOD_RTOL:.1%}): a run "
            "at another rate is another condition; capture or import it against a scene with "
            "its period"
        )


def check_scene_binding(capture: Capture, scene: Scene) -> None:
    """Refuse a capture that was not made with ``scene`` (its name, content and period).

    A capture records the scene it was made with (``capture.scene``, ``scene_name``,
    ``scene_sha256``) and its sample period. It belongs to ``scene`` when the names agree,
    so does every field but the free-text ``description``, and its period is the scene's
    (:func:`check_sample_period`): a capture of another condition copied into this
    condition's folder is refused, as is one made before the scene was changed or one logged
    at another rate.

    Parameters
    ----------
    capture : Capture
        A capture as read by :func:`read_capture`.
    scene : Scene
        The condition it is pooled into.

    Raises
    ------
    CaptureError
        Naming the file, the two scenes and the differing fields (or the two periods).

    """
    where = str(capture.path or "<capture>")
    recorded = _scene_of(capture.info, where)
    if recorded.name != scene.name:
        raise CaptureError(
            f"{where}: a capture of scene {recorded.name!r} (metadata capture.scene_name) "
            f"cannot be pooled into {scene.name!r}; move it to the folder of its own scene"
        )
    strip = lambda m: {k: v for k, v in m.items() if k != "description"}  # noqa: E731
    diff = _differences(strip(recorded.mapping), strip(scene.mapping))
    if diff:
        shown = "; ".join(diff[:4]) + (f"; and {len(diff) - 4} more" if len(diff) > 4 else "")
        raise CaptureError(
            f"{where}: captured with a different version of scene {scene.name!r}: {shown}; "
            "re-capture it with the current scene, or restore the scene it was made with"
        )
    check_sample_period(capture.sample_period_s, scene,
                        f"{where}: metadata capture.sample_period_s")


def check_same_scene(captures: Sequence[Capture]) -> None:
    """Refuse runs that are pooled together but were made with different scenes.

    Parameters
    ----------
    captures : sequence of Capture
        Runs pooled into one result (e.g. the open-loop identification's runs).

    """
    if captures:
        first = _scene_of(captures[0].info, str(captures[0].path or "<capture>"))
        for cap in captures[1:]:
            check_scene_binding(cap, first)


def read_capture(path: str | Path, *, allow_gaps: bool = False,
                 scene: Scene | None = None) -> Capture:
    """Read and validate a capture (``.parquet``, or a ``.partial`` journal).

    Parameters
    ----------
    path : str or Path
        The capture file.
    allow_gaps : bool
        Accept lost frames (steps of ``seq`` larger than one) instead of refusing the file.
    scene : Scene, optional
        The condition the capture is read for: refuse it unless it was made with this scene
        (:func:`check_scene_binding`).

    Returns
    -------
    Capture

    Raises
    ------
    CaptureError
        Naming the file and the problem: unreadable file, missing metadata, missing column or
        wrong dtype, NaN or infinite values, time not increasing, samples not at the claimed
        sample period, or gaps (unless ``allow_gaps``).

    """
    path = Path(path)
    if not path.is_file():
        raise CaptureError(f"{path}: capture file not found")
    if path.name.endswith(WIRE_SUFFIX):
        raise CaptureError(f"{path}: a wire journal; read its frames journal "
                           f"{path.name.removesuffix(WIRE_SUFFIX)}{PARTIAL_SUFFIX}")
    if path.suffix == PARTIAL_SUFFIX:
        table, metadata = _recover(path)
    else:
        try:
            pf = pq.ParquetFile(path)
            metadata = _metadata(pf.schema_arrow, path)
            table = pf.read()
        except (pa.ArrowInvalid, OSError, UnicodeDecodeError) as exc:  # a flipped name byte
            raise CaptureError(f"{path}: not a readable parquet file: "
                               f"{short_repr(str(exc))}") from None
    _check_columns(table.schema, path)
    for name in COLUMNS:
        nulls = table.column(name).null_count
        if nulls:
            raise CaptureError(f"{path}: column '{name}' has {nulls} null values (a capture "
                               "has a value in every row; re-capture or repair the file)")
    data = table.select(list(COLUMNS)).to_pandas()
    _check_values(data, float(metadata["capture"]["sample_period_s"]), path, allow_gaps)
    capture = Capture(data=data, metadata=metadata, path=path)
    if scene is not None:
        check_scene_binding(capture, scene)
    return capture


def _check_columns(schema: pa.Schema, path: Path) -> None:
    for name, (typ, _, _) in COLUMNS.items():
        if name not in schema.names:
            raise CaptureError(f"{path}: required column '{name}' is missing")
        got = schema.field(name).type
        if got != typ:
            raise CaptureError(f"{path}: column '{name}' has dtype {got}, expected {typ}")


def _check_values(data: pd.DataFrame, T: float, path: Path, allow_gaps: bool) -> None:
    for name in _FLOATS:
        bad = ~np.isfinite(data[name].to_numpy())
        if bad.any():
            raise CaptureError(
                f"{path}: column '{name}' has {int(bad.sum())} NaN/inf values "
                f"(first at row {int(np.argmax(bad))})"
            )
    if len(data) < 2:
        return
    t = data["time_s"].to_numpy()
    seq = data["seq"].to_numpy().astype(np.int64)
    dseq = np.diff(seq)
    if np.any(dseq <= 0):
        row = int(np.argmax(dseq <= 0)) + 1
        raise CaptureError(f"{path}: column 'seq' does not increase at row {row}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise CaptureError(f"{path}: column 'time_s' does not increase at row "
                           f"{int(np.argmax(dt <= 0)) + 1}")
    # Each step of time must be its number of samples times T (a device clock may jitter by
    # less than a quarter sample; more means the claimed rate is wrong).
    off = np.abs(dt - dseq * T)
    if np.any(off > 0.25 * T):
        row = int(np.argmax(off > 0.25 * T)) + 1
        raise CaptureError(
            f"{path}: samples are not at the claimed sample period {T} s "
            f"(row {row}: time step {dt[row - 1]:.6g} s for {dseq[row - 1]} sample(s)); "
            "check metadata capture.sample_period_s"
        )
    # Over the whole run the claimed period must hold to 0.1 % (a quarter-sample jitter at
    # each end allowed): a 24 % wrong period passed the step test above.
    span, steps = float(t[-1] - t[0]), int(seq[-1] - seq[0])
    if abs(span / steps - T) > max(1e-3, 0.5 / steps) * T:
        raise CaptureError(
            f"{path}: metadata capture.sample_period_s = {T} s but the samples are "
            f"{span / steps:.6g} s apart on average ({steps} samples in {span:.6g} s); "
            "fix the metadata or re-capture"
        )
    gaps = dseq > 1
    if gaps.any() and not allow_gaps:
        raise CaptureError(
            f"{path}: {int((dseq[gaps] - 1).sum())} lost frame(s) in {int(gaps.sum())} gap(s), "
            f"first after seq {int(seq[np.argmax(gaps)])}; pass allow_gaps=True to accept them"
        )
