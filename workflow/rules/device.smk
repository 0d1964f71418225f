# Hardware capture (docs/capturing-from-your-device.md): `snakemake capture_device` records the
# on-device excitation of each device.scenes variant from the device on device.port into
# data/captures/{variant}/dev<N>.parquet (dev0 .. dev{runs-1}; a capture already there is kept)
# through the capture journal. Never part of a plain run: the rule has no outputs, so nothing
# depends on it, and its captures are inputs that the next invocation lists like any other.
# No port, or no device answering on it: one line on the console, nothing written, the
# simulated runs stand.
from hapfid.capture.session import device_plan

DEVICE = config.get("device", {})
try:
    DEVICE_PLAN = device_plan(DEVICE.get("scenes", []), DEVICE.get("runs", 1))
except ValueError as _exc:
    print(f"hapfid: invalid configuration: {_exc}", file=sys.stderr)
    raise SystemExit(1) from None


rule capture_device:
    message:
        "Capture from the device on {params.port}: the on-device excitation of "
        "{params.variants}"
    input:
        scenes=sorted({entry.scene_file for entry in DEVICE_PLAN}),
    params:
        port=DEVICE.get("port") or "",
        baudrate=DEVICE.get("baudrate", 921600),
        silent_timeout_s=DEVICE.get("silent_timeout_s", 3.0),
        plan=[[entry.scene_file, entry.scene_name, entry.runs] for entry in DEVICE_PLAN],
        variants=", ".join(entry.scene_name for entry in DEVICE_PLAN) or "(none)",
    log:
        out("logs/capture_device.log"),
    localrule: True
    conda:
        "../envs/hapfid.yaml"
    script:
        "../../scripts/capture_device.py"
