"""Capture: runs from a device over a serial link, or from the simulator when none is attached.

* :mod:`.protocol`: the binary frame format (``docs/protocol.md``) and its streaming parser;
* :mod:`.link`: the pyserial host driver (discovery, low latency, chunked reads, timeouts);
* :mod:`.emulator`: a device emulator speaking the protocol over a pty or ``loop://``,
  backed by the simulator, with fault injection;
* :mod:`.record`: one run from a scene file into ``data/captures/{scene}/{run}.parquet``.
"""

from .record import CAPTURE_DIR, capture_files, capture_plan, run_seed, simulate_run

__all__ = ["CAPTURE_DIR", "capture_files", "capture_plan", "run_seed", "simulate_run"]
