"""Read a lab's ROS bag (ROS 1 ``.bag``; ROS 2 sqlite3 or mcap) as the columns of a capture.

Bags are read with `rosbags <https://gitlab.com/ternaris/rosbags>`_, a pure-Python reader
(the optional extra ``pip install "hapfid[rosbag]"``), with the message definitions the bag
carries (else the ROS 2 Humble / ROS 1 Noetic types). :func:`hapfid.capture.importer.import_log`
calls :func:`read_bag`; everything after it (units, sample numbers, ``read_capture``'s
validation, provenance) is the CSV path's.

Field paths
-----------
A capture field's source is a topic and a path into its message, e.g.
``position=/joint_states.position[0]``, ``force=/wrench.wrench.force.x``,
``command=/command.data[0]``: the topic up to the first ``.``, then attribute names and
0-based indices. A number (``command=0``) is a constant, as for CSV.

Time
----
Each topic's time is its messages' ``header.stamp`` where the message type has a header,
else the bag's receive time (``time`` unmapped). ``time=header`` insists on header stamps
(a topic without one is refused) and ``time=receive`` takes the receive time for every topic.
Which one each topic used is recorded in the capture's provenance
(``capture.import.topics.{topic}.time``).

Join
----
The samples are the messages of the position's topic; every other topic contributes the
message at the **same** stamp (``join="exact"``) or, if asked, the **nearest** one within
half a sample period (``join="nearest"``, strictly closer than T/2, so no message can serve
two samples). Topics whose median message periods differ by more than 1 % are refused, naming
both. Samples at the start or the end that a slower-to-start topic does not cover are left
out (and counted in the provenance); a sample inside the run without its partner is refused
unless gaps are allowed, when it is a lost sample like any other.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import CaptureError
from ..provenance import file_sha256

__all__ = [
    "BAG_SUFFIXES",
    "JOINS",
    "RATE_RTOL",
    "TIME_SOURCES",
    "FieldPath",
    "bag_files",
    "bag_sha256",
    "is_bag",
    "parse_field_path",
    "read_bag",
]

#: Files that are bags: ROS 1, ROS 2 sqlite3, ROS 2 mcap (a ROS 2 bag folder holds one of the
#: latter two beside its ``metadata.yaml``).
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
#: How topics are joined to the position's samples.
JOINS = ("exact", "nearest")
#: ``time=`` values of a bag's mapping (unmapped: header stamps where a message has them).
TIME_SOURCES = ("header", "receive")
#: Largest relative difference of two topics' median message periods.
RATE_RTOL = 0.01

_PATH = re.compile(r"^(?P<topic>/[^.\[\]\s]*)(?P<rest>(?:\.[A-Za-z_]\w*|\[\d+\])+)$")
_STEP = re.compile(r"\.([A-Za-z_]\w*)|\[(\d+)\]")


@dataclass(frozen=True)
class FieldPath:
    """A topic and the path of one number in its messages.

    Attributes
    ----------
    topic : str
        The topic, e.g. ``/joint_states``.
    steps : tuple
        Attribute names (str) and 0-based indices (int), in order.
    text : str
        The path as given, e.g. ``/joint_states.position[0]``.
    """

    topic: str
    steps: tuple[str | int, ...]
    text: str

    @property
    def field(self) -> str:
        """The path inside the message, e.g. ``position[0]``."""
        return self.text[len(self.topic):].lstrip(".")


def parse_field_path(text: str, key: str = "field") -> FieldPath:
    """Parse ``/topic.field.sub[0]``.

    Parameters
    ----------
    text : str
        The mapping's source.
    key : str
        The capture field it is mapped to, for messages.

    Returns
    -------
    FieldPath

    Raises
    ------
    CaptureError
        If ``text`` is not a topic followed by a field path.
    """
    match = _PATH.match(text.strip())
    if not match or not match["rest"].startswith("."):
        raise CaptureError(
            f"mapping: {key}={text!r} is not a topic and a field path; in a ROS bag give "
            f"/topic.field[index], e.g. {key}=/joint_states.position[0] or "
            f"{key}=/wrench.wrench.force.x"
        )
    steps = tuple(name if name else int(index) for name, index in _STEP.findall(match["rest"]))
    return FieldPath(match["topic"], steps, text.strip())


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a ROS bag: a ``.bag``/``.db3``/``.mcap`` file or a ROS 2 bag folder.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    bool
    """
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in BAG_SUFFIXES


def bag_files(path: str | Path) -> list[Path]:
    """The files of a bag: the file itself, or a ROS 2 folder's files (sorted).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    list of Path
    """
    path = Path(path)
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
    return [path]


def bag_sha256(path: str | Path) -> str:
    """The sha256 of a bag file, or of a ROS 2 folder's list of ``name sha256`` lines.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    str
    """
    path = Path(path)
    if not path.is_dir():
        return file_sha256(path)
    lines = "".join(f"{p.name} {file_sha256(p)}\n" for p in bag_files(path))
    return hashlib.sha256(lines.encode()).hexdigest()


def _storage(path: Path) -> str:
    if path.suffix.lower() == ".bag":
        return "ros1"
    names = [p.suffix.lower() for p in bag_files(path)]
    return "ros2-mcap" if ".mcap" in names else "ros2-sqlite3"


def _open(path: Path):  # noqa: ANN202 - a rosbags AnyReader (not yet open)
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise CaptureError(
            f"{path}: reading ROS bags needs rosbags: pip install \"hapfid[rosbag]\""
        ) from None
    ros1 = path.suffix.lower() == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    return AnyReader([path], default_typestore=store)


def _fields_of(msg: Any) -> list[str]:
    return [name for name in getattr(msg, "__dataclass_fields__", {}) if not name.startswith("_")]


def _value(msg: Any, fp: FieldPath, key: str, where: str) -> float:
    node, walked = msg, fp.topic
    for step in fp.steps:
        if isinstance(step, str):
            if not hasattr(node, step) or step.startswith("_"):
                raise CaptureError(
                    f"{where}: {fp.text} (mapped to {key}): {walked} has no field {step!r}; "
                    f"its fields are {_fields_of(node)}"
                )
            node = getattr(node, step)
            walked += f".{step}"
        else:
            try:
                size = len(node)
            except TypeError:
                raise CaptureError(f"{where}: {fp.text} (mapped to {key}): {walked} is not an "
                                   "array, it cannot be indexed") from None
            if step >= size:
                raise CaptureError(
                    f"{where}: {fp.text} (mapped to {key}): {walked} has {size} element(s); "
                    "indices count from 0"
                )
            node = node[step]
            walked += f"[{step}]"
    if isinstance(node, bool | np.bool_) or not isinstance(node, int | float | np.number):
        kind = type(node).__name__
        hint = f"; its fields are {_fields_of(node)}" if _fields_of(node) else ""
        raise CaptureError(f"{where}: {fp.text} (mapped to {key}) is a {kind}, not a number"
                           f"{hint}")
    return float(node)


def _stamp_ns(msg: Any) -> int | None:
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None or not hasattr(stamp, "sec"):
        return None
    return int(stamp.sec) * 1_000_000_000 + int(getattr(stamp, "nanosec", 0))


@dataclass
class _Topic:
    name: str
    msgtype: str
    time: str  # "header.stamp" or "receive"
    ns: np.ndarray
    values: dict[str, np.ndarray]

    @property
    def period_ns(self) -> float:
        return float(np.median(np.diff(self.ns)))


def _read_topics(reader: Any, path: Path, wanted: Mapping[str, FieldPath],
                 time: str | None) -> dict[str, _Topic]:
    topics = reader.topics
    names = list(dict.fromkeys(fp.topic for fp in wanted.values()))
    for name in names:
        if name not in topics:
            known = ", ".join(f"{t} ({info.msgtype})" for t, info in sorted(topics.items()))
            keys = [k for k, fp in wanted.items() if fp.topic == name]
            raise CaptureError(f"{path}: no topic {name!r} (mapped to {', '.join(keys)}); the "
                               f"bag's topics are {known or 'none'}")
    by_topic: dict[str, list[tuple[str, FieldPath]]] = {n: [] for n in names}
    for key, fp in wanted.items():
        by_topic[fp.topic].append((key, fp))
    rows: dict[str, dict[str, list]] = {n: {"ns": []} | {k: [] for k, _ in by_topic[n]}
                                        for n in names}
    source: dict[str, str] = {}
    msgtype: dict[str, str] = {}
    connections = [c for c in reader.connections if c.topic in by_topic]
    for connection, receive_ns, raw in reader.messages(connections=connections):
        name = connection.topic
        msg = reader.deserialize(raw, connection.msgtype)
        if name not in source:
            msgtype[name] = connection.msgtype
            has_header = _stamp_ns(msg) is not None
            if time == "header" and not has_header:
                raise CaptureError(
                    f"{path}: topic {name} ({connection.msgtype}) has no header stamp; map "
                    "time=receive, or leave time unmapped (header stamps where a message has "
                    "one, else the receive time)"
                )
            source[name] = "header.stamp" if has_header and time != "receive" else "receive"
        where = f"{path}: message {len(rows[name]['ns'])} of {name}"
        rows[name]["ns"].append(_stamp_ns(msg) if source[name] == "header.stamp"
                                else int(receive_ns))
        for key, fp in by_topic[name]:
            rows[name][key].append(_value(msg, fp, key, where))
    out = {}
    for name in names:
        ns = np.asarray(rows[name]["ns"], dtype=np.int64)
        if ns.size < 2:
            raise CaptureError(f"{path}: topic {name} has {ns.size} message(s); a run needs "
                               "at least two")
        order = np.argsort(ns, kind="stable")
        ns = ns[order]
        same = np.flatnonzero(np.diff(ns) == 0)
        if same.size:
            raise CaptureError(
                f"{path}: topic {name}: {same.size} message(s) repeat the {source[name]} time "
                f"of the one before (first at {ns[same[0]] * 1e-9:.9f} s); a sample's stamp "
                "must be its own"
            )
        values = {k: np.asarray(v, dtype=float)[order]
                  for k, v in rows[name].items() if k != "ns"}
        out[name] = _Topic(name, msgtype[name], source[name], ns, values)
    return out


def _check_rates(topics: Mapping[str, _Topic], reference: str, path: Path) -> None:
    ref = topics[reference]
    for topic in topics.values():
        a, b = ref.period_ns, topic.period_ns
        if abs(a - b) > RATE_RTOL * min(a, b):
            raise CaptureError(
                f"{path}: mismatched rates: {ref.name} has a message every {a * 1e-6:.6g} ms "
                f"({1e9 / a:.6g} Hz) and {topic.name} every {b * 1e-6:.6g} ms "
                f"({1e9 / b:.6g} Hz); a capture pairs one message of each per sample: record "
                "the topics at one rate (or resample one) before importing"
            )


def _match(ref_ns: np.ndarray, other: _Topic, join: str, period_ns: float, path: Path,
           reference: str) -> tuple[np.ndarray, np.ndarray]:
    """Index into ``other`` for each reference stamp and whether it matched."""
    ns = other.ns
    right = np.searchsorted(ns, ref_ns)
    if join == "exact":
        idx = np.minimum(right, ns.size - 1)
        return idx, ns[idx] == ref_ns
    left = np.maximum(right - 1, 0)
    right = np.minimum(right, ns.size - 1)
    d_left, d_right = np.abs(ref_ns - ns[left]), np.abs(ns[right] - ref_ns)
    idx = np.where(d_right < d_left, right, left)
    matched = 2 * np.abs(ns[idx] - ref_ns) < period_ns
    used, counts = np.unique(idx[matched], return_counts=True)
    if np.any(counts > 1):
        k = int(used[np.argmax(counts > 1)])
        raise CaptureError(
            f"{path}: join nearest: the {other.name} message at {ns[k] * 1e-9:.9f} s is within "
            f"half a period of two {reference} samples; their stamps are closer than the "
            "sample period (check --sample-period)"
        )
    return idx, matched


def read_bag(
    path: str | Path,
    wanted: Mapping[str, str],
    *,
    sample_period_s: float,
    time: str | None = None,
    join: str = "exact",
    allow_gaps: bool = False,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read the mapped fields of a bag as one row per sample of the position's topic.

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag``, a ROS 2 bag folder, or its ``.db3`` / ``.mcap`` file.
    wanted : mapping
        Capture field (``position``, ``force``, ``command``, ``seq``, ``flags``) -> field path
        (``/topic.field[0]``); ``position`` is required. Constants are the caller's.
    sample_period_s : float
        The sample period T: the ``nearest`` join's window is T/2.
    time : {None, "header", "receive"}
        Where each topic's time comes from (see the module docstring).
    join : {"exact", "nearest"}
        How the other topics are paired with the position's samples.
    allow_gaps : bool
        Accept a sample inside the run without its partner in another topic (it is left out,
        a lost sample); else refuse it.

    Returns
    -------
    raw : dict
        ``time`` (s from the first sample) and each wanted field, one value per sample.
    info : dict
        For the provenance: storage, time source, join, per-topic type, time source, message
        count, median period and unmatched messages, the first sample's stamp.

    Raises
    ------
    CaptureError
        If rosbags is missing, the bag cannot be read, a topic or field is missing or not a
        number, a topic repeats a stamp, rates differ, or samples have no partner.
    """
    path = Path(path)
    if join not in JOINS:
        raise CaptureError(f"join = {join!r}: give one of {', '.join(JOINS)}")
    if time is not None and time not in TIME_SOURCES:
        raise CaptureError(
            f"{path}: time={time!r}: in a ROS bag time comes from the messages: leave it "
            "unmapped (header stamps where a message has one, else the bag's receive time), "
            "or give time=header or time=receive"
        )
    if "position" not in wanted:
        raise CaptureError(f"{path}: map position to a topic's field (position=/topic.field)")
    paths = {}
    for key, text in wanted.items():
        try:
            paths[key] = parse_field_path(text, key)
        except CaptureError as exc:
            raise CaptureError(f"{path}: {exc}") from None
    try:
        with _open(path) as reader:
            topics = _read_topics(reader, path, paths, time)
    except CaptureError:
        raise
    except Exception as exc:  # rosbags' own errors: a damaged or foreign file  # noqa: BLE001
        raise CaptureError(f"{path}: not a readable ROS bag ({type(exc).__name__}: {exc})"
                           ) from None
    reference = paths["position"].topic
    _check_rates(topics, reference, path)
    ref = topics[reference]
    period_ns = sample_period_s * 1e9
    keep = np.ones(ref.ns.size, dtype=bool)
    picks: dict[str, np.ndarray] = {}
    for name, topic in topics.items():
        if name == reference:
            continue
        idx, matched = _match(ref.ns, topic, join, period_ns, path, reference)
        picks[name] = idx
        inside = np.flatnonzero(~matched)
        covered = np.flatnonzero(matched)
        if covered.size == 0:
            raise CaptureError(
                f"{path}: no {reference} sample has a {topic.name} message at "
                f"{'the same stamp' if join == 'exact' else 'less than half a period'}; "
                f"{reference} uses {ref.time}, {topic.name} {topic.time}"
                + ("; join them by the nearest stamp (--join nearest)" if join == "exact"
                   else "")
            )
        inside = inside[(inside > covered[0]) & (inside < covered[-1])]
        if inside.size and not allow_gaps:
            k = int(inside[0])
            raise CaptureError(
                f"{path}: {inside.size} {reference} sample(s) inside the run have no "
                f"{topic.name} message at "
                f"{'the same stamp' if join == 'exact' else 'less than half a period'} "
                f"(first at {(ref.ns[k] - ref.ns[0]) * 1e-9:.9f} s into the bag; {reference} "
                f"uses {ref.time}, {topic.name} {topic.time}); "
                + ("join them by the nearest stamp (--join nearest), or " if join == "exact"
                   else "")
                + "allow the gaps (--allow-gaps)"
            )
        keep &= matched
    if not keep.any():
        raise CaptureError(f"{path}: no sample has a message of every mapped topic")
    rows = np.flatnonzero(keep)
    stamps = ref.ns[rows]
    raw: dict[str, np.ndarray] = {"time": (stamps - stamps[0]).astype(float) * 1e-9}
    used: dict[str, int] = {}
    for key, fp in paths.items():
        topic = topics[fp.topic]
        index = rows if fp.topic == reference else picks[fp.topic][rows]
        raw[key] = topic.values[key][index]
        used[fp.topic] = int(np.unique(index).size)
    info = {
        "storage": _storage(path),
        "time": time or "header where the message has one, else receive",
        "join": join,
        "reference_topic": reference,
        "first_stamp_ns": int(stamps[0]),
        "topics": {
            name: {"type": t.msgtype, "time": t.time, "messages": int(t.ns.size),
                   "median_period_s": t.period_ns * 1e-9,
                   "unused_messages": int(t.ns.size - used[name])}
            for name, t in topics.items()
        },
    }
    return raw, info
