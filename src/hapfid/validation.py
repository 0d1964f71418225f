"""One validation door for every file hapfid reads: scenes, config, capture metadata, trials.

Every input passes the same checks, in the same order, and every refusal is one bounded line
that names the file, the field and the fix (never a dump of the value or of a schema):

1. **Text** (:func:`read_text`): the file exists, is at most :data:`MAX_FILE_BYTES`, and is
   UTF-8 (a refusal names the byte offset).
2. **YAML** (:func:`load_yaml`): a strict loader -- duplicate keys are refused (a second
   ``environment:`` silently replaced the first), scalars resolve as in YAML 1.2's core
   schema (``1:00`` is a string, not the sexagesimal 60; ``012`` is 12; ``yes`` is a string;
   ``1e3`` is a number), and aliases are limited (:data:`MAX_ALIASES` uses, and
   :data:`MAX_NODES` values once expanded), so a 500-byte "billion laughs" document is refused
   at once instead of filling memory.
3. **Structure** (:func:`check_structure`): nesting depth and expanded size bounded; every
   number finite (JSON schema's ``exclusiveMinimum: 0`` lets NaN through: every comparison
   with NaN is false); integers are integers (``2000.0`` is not a grid size).
4. **Schema** (:func:`check_schema`): JSON schema (draft 2020-12) with integer meaning a true
   integer; the message is built from the failing field, its constraint and a short repr of
   the value (at most :data:`MAX_VALUE_REPR` characters), plus the field's description.

Callers pass the error class to raise (:class:`~hapfid.exceptions.SceneError`,
:class:`~hapfid.exceptions.ConfigError`, :class:`~hapfid.exceptions.CaptureError`,
:class:`~hapfid.exceptions.TrialDataError`), so each input keeps its own error type.
"""

from __future__ import annotations

import functools
import itertools
import math
import re
import reprlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from . import _yaml
from .exceptions import HapfidError

__all__ = [
    "MAX_ALIASES",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_MESSAGE",
    "MAX_NODES",
    "MAX_SCENE_MAGNITUDE",
    "MAX_VALUE_REPR",
    "StrictLoader",
    "RELEASE_PATTERN",
    "bounded",
    "check_finite",
    "check_release_name",
    "check_schema",
    "check_structure",
    "check_workflow_config",
    "config_door",
    "config_file_door",
    "describe_error",
    "load_yaml",
    "loads_yaml",
    "read_text",
    "short_repr",
]

#: Largest input text file read (scenes, config, trial CSVs): 16 MiB.
MAX_FILE_BYTES = 16 * 2**20
#: Most alias uses (``*name``) in one YAML document.
MAX_ALIASES = 64
#: Most values in a document or metadata record once aliases are expanded.
MAX_NODES = 200_000
#: Deepest nesting of mappings and lists.
MAX_DEPTH = 64
#: Longest error message (characters); longer ones are cut with a note.
MAX_MESSAGE = 2000
#: Longest repr of an offending value inside a message.
MAX_VALUE_REPR = 80
#: Largest magnitude of any number in a scene (SI units; no display quantity comes near it).
MAX_SCENE_MAGNITUDE = 1e12

ErrorType = type[HapfidError]


def bounded(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` cut to ``limit`` characters, saying how much was left out.

    Parameters
    ----------
    text : str
        The message.
    limit : int, optional
        Largest length in characters.

    """
    if len(text) <= limit:
        return text
    return text[: limit - 40] + f" ... [{len(text) - limit + 40} characters cut]"


_repr = reprlib.Repr()
_repr.maxstring = MAX_VALUE_REPR - 10
_repr.maxother = MAX_VALUE_REPR
_repr.maxlist = _repr.maxdict = _repr.maxtuple = _repr.maxset = 4
_repr.maxlevel = 2


def short_repr(value: Any) -> str:
    """A repr of ``value`` of at most :data:`MAX_VALUE_REPR` characters.

    Parameters
    ----------
    value : Any
        The value to show.

    """
    text = _repr.repr(value)
    return text if len(text) <= MAX_VALUE_REPR else text[: MAX_VALUE_REPR - 3] + "..."


def _fail(error: ErrorType, source: str, message: str) -> HapfidError:
    return error(bounded(f"{source}: {message}"))


# --- 1. text ---------------------------------------------------------------------------------
def read_text(path: str | Path, error: ErrorType, what: str = "file",
              max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path``, or ``error`` naming the file and the fix.

    Parameters
    ----------
    path : str or Path
        The file.
    error : type
        The :class:`~hapfid.exceptions.HapfidError` subclass to raise.
    what : str
        What the file is, for messages (``"scene file"``).
    max_bytes : int
        Largest accepted size.

    """
    path = Path(path)
    if not path.is_file():
        raise _fail(error, str(path), f"{what} not found (check the path)")
    size = path.stat().st_size
    if size > max_bytes:
        raise _fail(error, str(path), f"{what} is {size} bytes, more than the {max_bytes} "
                    "accepted (is it the right file?)")
    raw = path.read_bytes()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _fail(
            error, str(path),
            f"{what} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
            "save it as UTF-8",
        ) from None


# --- 2. YAML ---------------------------------------------------------------------------------
class StrictLoader(yaml.SafeLoader):
    """A safe YAML loader: YAML 1.2 core scalars, no duplicate keys, limited aliases.

    Parameters
    ----------
    stream : str, bytes or file-like
        The YAML text (as for :class:`yaml.SafeLoader`).

    """

    yaml_implicit_resolvers: dict = {}  # replaced below by the YAML 1.2 core schema

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._aliases = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 - PyYAML hook
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise yaml.YAMLError(
                    f"more than {MAX_ALIASES} alias uses (line {mark.line + 1}); write the "
                    "values out instead of repeating anchors"
                )
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> dict:  # noqa: D102
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        None, None, "a mapping key must be a plain value", key_node.start_mark
                    ) from None
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None,
                        f"duplicate key {short_repr(key)} (first on line {seen[key] + 1}); "
                        "a second entry would silently replace the first: keep one",
                        key_node.start_mark,
                    )
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_INT10 = re.compile(r"^[-+]?[0-9]+$")
_INT8 = re.compile(r"^0o[0-7]+$")
_INT16 = re.compile(r"^0x[0-9a-fA-F]+$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
_INF = re.compile(r"^[-+]?\.(inf|Inf|INF)$")
_NAN = re.compile(r"^\.(nan|NaN|NAN)$")


def _construct_int(loader: StrictLoader, node: Any) -> int:
    text = loader.construct_scalar(node)
    if _INT8.match(text):
        return int(text[2:], 8)
    if _INT16.match(text):
        return int(text[2:], 16)
    return int(text, 10)


def _construct_float(loader: StrictLoader, node: Any) -> float:
    text = loader.construct_scalar(node)
    if _INF.match(text):
        return -math.inf if text.startswith("-") else math.inf
    if _NAN.match(text):
        return math.nan
    return float(text)


StrictLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
StrictLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)
for _tag, _pattern, _first in (
    ("bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    ("null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
    ("float", r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
              r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", "-+0123456789."),
):
    StrictLoader.add_implicit_resolver(f"tag:yaml.org,2002:{_tag}", re.compile(_pattern),
                                       list(_first))


def loads_yaml(text: str, source: str, error: ErrorType) -> Any:
    """Parse YAML text with :class:`StrictLoader`; ``error`` names ``source``, line and fix.

    Parameters
    ----------
    text : str
        YAML text.
    source : str
        What the text is (a file name), named in every refusal.
    error : type of HapfidError
        The error class to raise (``SceneError``, ``ConfigError``, ...).

    """
    try:
        _count_nodes(text, source, error)
        data = yaml.load(text, Loader=StrictLoader)  # noqa: S506 - StrictLoader is safe
    except yaml.YAMLError as exc:
        raise _fail(error, source, f"not valid YAML: {_yaml_message(exc)}") from None
    except RecursionError:
        raise _fail(error, source, f"YAML nested deeper than {MAX_DEPTH} levels") from None
    check_structure(data, source, error, finite=False)  # numbers: the caller's schema
    return data


def _count_nodes(text: str, source: str, error: ErrorType) -> None:
    """Refuse more than :data:`MAX_NODES` values before the line-tracking loader builds any.

    The strict loader is pure Python (about 50 kB/s, and 100 bytes of memory per byte of
    text): a 4.5 MB list took 87 s and 1 GB before the structure check refused it. libyaml's
    event scanner counts the values of the same text at C speed and stops at the bound, so a
    refusal costs a fraction of a second whatever the file's size (decision 0171).
    """
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    nodes = (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)
    try:
        count = 0
        while loader.check_event():
            if isinstance(loader.get_event(), nodes):
                count += 1
                if count > MAX_NODES:
                    raise _fail(error, source, f"more than {MAX_NODES} values; is it the right "
                                "file?")
    finally:
        loader.dispose()


def load_yaml(path: str | Path, error: ErrorType, what: str = "file") -> Any:
    """Read and parse a YAML file through the door (:func:`read_text`, :func:`loads_yaml`).

    Parameters
    ----------
    path : str or Path
        The YAML file.
    error : type of HapfidError
        The error class to raise (``SceneError``, ``ConfigError``, ...).
    what : str, optional
        What the file is, for the messages (``"scene file"``, ...).

    """
    return loads_yaml(read_text(path, error, what), str(path), error)


def _yaml_message(exc: yaml.YAMLError) -> str:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        return where + " ".join(p for p in (exc.context, exc.problem) if p)
    return str(exc)


# --- 3. structure ----------------------------------------------------------------------------
def check_structure(data: Any, source: str, error: ErrorType, *, finite: bool = True,
                    max_magnitude: float | None = None) -> None:
    """Refuse over-deep or over-large data, and (``finite``) any NaN or infinite number.

    Walks ``data`` counting every value as often as it appears (aliases expanded), stopping
    at :data:`MAX_NODES` values or :data:`MAX_DEPTH` levels.

    Parameters
    ----------
    data : Any
        Parsed data (mappings, lists, scalars).
    source : str
        What the data came from, named in every refusal.
    error : type of HapfidError
        The error class to raise.
    finite : bool, optional
        Also refuse NaN and infinite floats.
    max_magnitude : float, optional
        Also refuse numbers (not booleans) larger than this in magnitude (a scene's SI
        values: :data:`MAX_SCENE_MAGNITUDE`).

    """
    budget = [MAX_NODES]

    def walk(node: Any, path: tuple[str, ...]) -> None:
        budget[0] -= 1
        if budget[0] < 0:
            raise _fail(error, source, f"more than {MAX_NODES} values (aliases expanded); "
                        "is it the right file?")
        if len(path) > MAX_DEPTH:
            raise _fail(error, source, f"field {_dotted(path[:4])}...: nested deeper than "
                        f"{MAX_DEPTH} levels")
        if isinstance(node, Mapping):
            for key, value in node.items():
                walk(value, (*path, str(key)))
        elif isinstance(node, list | tuple):
            for i, value in enumerate(node):
                walk(value, (*path, str(i)))
        elif finite and isinstance(node, float) and not math.isfinite(node):
            raise _fail(error, source, f"field {_dotted(path)}: {node} is not a finite number "
                        "(give a finite value in SI units)")
        elif (max_magnitude is not None and isinstance(node, int | float)
              and not isinstance(node, bool) and abs(node) > max_magnitude):
            raise _fail(error, source, f"field {_dotted(path)}: {short_repr(node)} is beyond "
                        f"{max_magnitude:g} in magnitude (check the value and its SI unit)")

    walk(data, ())


def check_finite(data: Any, source: str, error: ErrorType) -> None:
    """Refuse any NaN or infinite number in ``data`` (see :func:`check_structure`).

    Parameters
    ----------
    data : Any
        Parsed data (mappings, lists, scalars).
    source : str
        What the data came from, named in every refusal.
    error : type of HapfidError
        The error class to raise.

    """
    check_structure(data, source, error, finite=True)


def _dotted(path: tuple[str, ...] | list[Any]) -> str:
    return ".".join(str(p) for p in path) or "(top level)"


# --- 4. schema -------------------------------------------------------------------------------
_VALIDATORS: dict[int, tuple[Any, Any]] = {}


def _validator(schema: Mapping[str, Any]) -> Any:
    """One validator per schema object (building one re-checks the schema: slow)."""
    hit = _VALIDATORS.get(id(schema))
    if hit is None or hit[0] is not schema:
        hit = _VALIDATORS[id(schema)] = (schema, _validator_class()(schema))
    return hit[1]


@functools.cache
def _validator_class() -> Any:
    import jsonschema

    base = jsonschema.Draft202012Validator

    def is_integer(checker: Any, value: Any) -> bool:
        return isinstance(value, int) and not isinstance(value, bool)

    return jsonschema.validators.extend(
        base, type_checker=base.TYPE_CHECKER.redefine("integer", is_integer)
    )


def check_schema(
    data: Any,
    schema: Mapping[str, Any],
    source: str,
    error: ErrorType,
    *,
    prefix: tuple[str, ...] = (),
    hint: Callable[[Any], str] | None = None,
) -> None:
    """Validate ``data`` against a JSON schema; the first error, bounded, as ``error``.

    Parameters
    ----------
    data : object
        The instance (already through :func:`check_structure`).
    schema : mapping
        A draft 2020-12 schema.
    source : str
        File name (or ``"<dict>"``) for the message.
    error : type
        Error class to raise.
    prefix : tuple of str
        Path of ``data`` inside the document (e.g. ``("effects", "delay")``).
    hint : callable, optional
        Extra fix text for an error (``jsonschema.ValidationError -> str``).

    """
    validator = _validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(e.absolute_path),
                                                                 list(map(str, e.absolute_path))))
    if not errors:
        return
    err = errors[0]
    path = (*prefix, *map(str, err.absolute_path))
    message = f"field {_dotted(path)}: {describe_error(err)}"
    extra = hint(err) if hint else ""
    description = (err.schema or {}).get("description") if isinstance(err.schema, dict) else None
    if extra:
        message += f" ({extra})"
    elif isinstance(description, str) and err.validator not in ("additionalProperties",):
        message += f" (the field: {bounded(' '.join(description.split()), 160)})"
    raise _fail(error, source, message)


def describe_error(err: Any) -> str:
    """A bounded one-line description of a jsonschema error (never the whole instance).

    Parameters
    ----------
    err : jsonschema.ValidationError
        One error of a schema validation.

    """
    kind, expected, value = err.validator, err.validator_value, err.instance
    if kind == "required":
        missing = [k for k in expected if isinstance(value, Mapping) and k not in value]
        return f"missing {', '.join(missing) or short_repr(expected)} (add it)"
    if kind == "additionalProperties":
        allowed = sorted((err.schema or {}).get("properties", {}))
        extra = [k for k in value if k not in allowed] if isinstance(value, Mapping) else []
        known = ", ".join(allowed[:24]) + (" ..." if len(allowed) > 24 else "")
        return (f"unknown key(s) {', '.join(map(short_repr, extra[:5]))} (remove or rename; "
                f"known: {known or 'none'})")
    if kind == "type":
        return f"{short_repr(value)} is not of type {expected}"
    if kind == "enum":
        shown = ", ".join(map(str, expected[:20])) + (" ..." if len(expected) > 20 else "")
        return f"{short_repr(value)} is not allowed (choose one of {shown})"
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=",
              "exclusiveMaximum": "<"}[kind]
        return f"{short_repr(value)} must be {op} {expected}"
    if kind == "pattern":
        return f"{short_repr(value)} does not match {expected}"
    if kind in ("minLength", "maxLength", "minItems", "maxItems"):
        return f"{short_repr(value)} has length {len(value)}; {kind} is {expected}"
    if kind == "propertyNames":
        return f"a key does not match its pattern ({short_repr(expected)})"
    if kind == "multipleOf":
        return f"{short_repr(value)} is not a multiple of {expected}"
    return f"{short_repr(value)} fails {kind} {short_repr(expected)}"


# --- workflow configuration ------------------------------------------------------------------
#: A release name: one path component, starting with a letter or digit.
RELEASE_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._+-]{0,63}$"


def check_release_name(name: Any, source: str = "config") -> str:
    """``name`` if it is a safe release directory name, else :class:`ConfigError`.

    A release is ``results/{release}/``: one path component (no ``/``, not ``.`` or ``..``),
    so a run can neither write outside ``results/`` nor add files inside a finished release
    (``0.1.0/sub``).

    Parameters
    ----------
    name : str
        The release name (``config["release"]`` or the package version).
    source : str
        Where it came from, for the message.

    """
    from .exceptions import ConfigError

    if not isinstance(name, str) or not re.match(RELEASE_PATTERN, name) or ".." in name:
        raise ConfigError(bounded(
            f"{source}: field release: {short_repr(name)} is not a release name (one folder "
            "name under results/: letters, digits, '.', '_', '+', '-', starting with a letter "
            "or digit, no '/' and no '..'; e.g. --config release=0.2.0)"))
    if name in _RESERVED_RELEASES:
        raise ConfigError(f"{source}: field release: {name!r} is reserved (results/{name}/ "
                          "holds the workflow's own files); choose another, e.g. 0.2.0")
    return name


#: Folders under results/ that are not releases: the build tree and display outputs.
_RESERVED_RELEASES = frozenset({"build", "displays", "benchmarks"})


def _bands(node: Any, path: tuple[str, ...]) -> list[tuple[str, list]]:
    out = []
    if isinstance(node, Mapping):
        for key, value in node.items():
            out += _bands(value, (*path, str(key)))
    elif isinstance(node, list) and path and "band" in path[-1]:
        if node and all(isinstance(v, list) for v in node):
            out += [(_dotted((*path, str(i))), v) for i, v in enumerate(node)]
        else:
            out.append((_dotted(path), node))
    return out


@functools.cache
def _trusted_yaml(path: str) -> Any:
    """A schema shipped with the workflow (trusted): parsed once, by libyaml when present."""
    return _yaml.safe_load(Path(path).read_text(encoding="utf-8"))


def _without_required(schema: Any) -> Any:
    # A copy of a JSON schema with every "required" list dropped (an overlay's schema).
    if isinstance(schema, dict):
        return {k: _without_required(v) for k, v in schema.items() if k != "required"}
    if isinstance(schema, list):
        return [_without_required(v) for v in schema]
    return schema


def check_workflow_config(
    config: Mapping[str, Any],
    configfiles: Any = (),
    schema_file: str | Path = "workflow/schemas/config.schema.yaml",
) -> None:
    """The workflow configuration through the door, before Snakemake's own validation.

    Checks each config file as text (UTF-8, duplicate keys, YAML 1.2 numbers, aliases) and
    against the schema, then the merged configuration (with ``--config`` overrides): finite
    numbers, the schema (bounded messages, never the schema itself), a safe ``release``,
    increasing band edges, and every sweep grid value applied to its base scene (an unknown
    path, or a delay that is not a whole number of samples, is refused here rather than at
    job time).

    Parameters
    ----------
    config : mapping
        The merged configuration (Snakemake's ``config``).
    configfiles : iterable of path
        The configuration files (Snakemake's ``workflow.configfiles``).
    schema_file : str or Path
        The configuration schema.

    Raises
    ------
    ConfigError
        Naming the file (or ``config``), the field and the fix.

    """
    import warnings

    from .exceptions import ConfigError, HapfidWarning
    from .scene import load_scene

    schema = _trusted_yaml(str(schema_file))
    # A file may overlay another (--configfile): each is checked for what it says, the merged
    # configuration below for what is required.
    overlay = _without_required(schema)
    for file in configfiles or ():
        data = load_yaml(file, ConfigError, "config file")
        check_structure(data, str(file), ConfigError)
        if data is not None:
            check_schema(data, overlay, str(file), ConfigError)
    source = "config (config files and --config)"
    check_structure(config, source, ConfigError)
    check_schema(dict(config), schema, source, ConfigError)
    if config.get("release") is not None:
        check_release_name(config["release"], source)
    for where, edges in _bands(config, ()):
        numbers = [e for e in edges if isinstance(e, int | float) and not isinstance(e, bool)]
        if len(numbers) == len(edges) and any(b <= a for a, b in itertools.pairwise(edges)):
            raise ConfigError(bounded(f"{source}: field {where}: band edges {short_repr(edges)} "
                                      "must increase (give them low to high)"))
    _check_capture_runs(config, source)
    for name, spec in (config.get("sweeps") or {}).items():
        where = f"sweeps.{name}"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HapfidWarning)
                base = load_scene(spec["scene"])
                for path, values in spec.get("grid", {}).items():
                    for value in values:
                        base.with_values({path: value})
        except HapfidError as exc:
            raise ConfigError(bounded(f"{source}: field {where}: {exc}")) from None


def _check_capture_runs(config: Mapping[str, Any], source: str) -> None:
    """``runs: 0`` only where every variant has device captures: else it estimates nothing."""
    import warnings

    from .capture.layout import CAPTURE_DIR
    from .exceptions import ConfigError, HapfidWarning
    from .scene import load_scene

    for i, entry in enumerate((config.get("capture") or {}).get("scenes") or []):
        if entry.get("runs", 1) != 0:
            continue
        where = f"{source}: field capture.scenes.{i}.runs"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HapfidWarning)
                variants = [v.name for _, v in load_scene(entry["scene"]).variants()]
        except HapfidError as exc:
            raise ConfigError(bounded(f"{where}: {exc}")) from None
        empty = [v for v in variants if not any(Path(CAPTURE_DIR, v).glob("*.parquet"))]
        if empty:
            raise ConfigError(bounded(
                f"{where}: 0 simulated runs and no device capture in {CAPTURE_DIR}/{empty[0]}/ "
                f"({len(empty)} of {len(variants)} variants): its estimates would have no "
                "data; give runs >= 1 or record captures first"))


def config_file_door(path: str | Path) -> None:
    """A config file as text and YAML, before Snakemake's ``configfile:`` reads it.

    Snakemake's own reader reports a non-UTF-8 or malformed file as a traceback of the
    Snakefile's line; this prints the door's one line naming the file and exits 1.

    Parameters
    ----------
    path : str or Path
        The config file (``config/config.yaml``).

    """
    import sys

    from .exceptions import ConfigError

    try:
        load_yaml(path, ConfigError, "config file")
    except HapfidError as exc:
        print(f"hapfid: invalid configuration: {exc}", file=sys.stderr)
        raise SystemExit(1) from None


def config_door(config: Mapping[str, Any], configfiles: Any = (),
                schema_file: str | Path = "workflow/schemas/config.schema.yaml") -> None:
    """:func:`check_workflow_config` for a Snakefile: print the refusal and exit 1.

    Ends the parse with the one-line message and no traceback (Snakemake would print the
    traceback of the Snakefile line, or its own dump of the schema).

    Parameters
    ----------
    config, configfiles, schema_file
        As for :func:`check_workflow_config`.

    """
    import sys

    try:
        check_workflow_config(config, configfiles, schema_file)
    except HapfidError as exc:
        print(f"hapfid: invalid configuration: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
