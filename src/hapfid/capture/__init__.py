"""Capture: runs from a device over a serial link, or from the simulator when none is attached.

* :mod:`.protocol`: the binary frame format (``docs/protocol.md``) and its streaming parser;
* :mod:`.link`: the pyserial host driver (discovery, low latency, chunked reads, timeouts);
* :mod:`.emulator`: a device emulator speaking the protocol over a pty or ``loop://``,
  backed by the simulator, with fault injection;
* :mod:`.logs`: the capture file (parquet columns, units, metadata), its journal and its
  validation on read;
* :mod:`.layout`: where captures live, which run names are reserved for the workflow;
* :mod:`.record`: one run from a scene file into ``{capture_dir}/{scene}/{run}.parquet``.
"""

from .._lazy import attach

_EXPORTS = {
    "CAPTURE_DIR": ".layout",
    "capture_files": ".layout",
    "capture_plan": ".layout",
    "check_run_name": ".layout",
    "folder_captures": ".layout",
    "simulated_file": ".layout",
    "variant_names": ".layout",
    "run_seed": ".record",
    "simulate_run": ".record",
    "Capture": ".logs",
    "CaptureWriter": ".logs",
    "check_scene_binding": ".logs",
    "read_capture": ".logs",
    "write_capture": ".logs",
}
__getattr__, __dir__, __all__ = attach(__name__, _EXPORTS)
