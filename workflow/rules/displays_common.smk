# Names, paths and targets of the displays workflow (workflow/rules/displays.smk): functions
# apart from the rules, as Snakemake's lint asks.
import re

from hapfid.capture.layout import folder_captures
from hapfid.display import DISPLAYS_DIR
from hapfid.display_scenes import display_door

DISP = config.get("displays", {})
# Every display scene through the door the `hapfid` commands use, now, before any job starts:
# a scene `hapfid margin` refuses ends the parse with its one-line message (decision 0175).
DISPLAYS = display_door(DISP.get("scenes", []))
# display name (the scene's `name`) -> scene file
DISPLAY_SCENES = DISPLAYS.scenes
# condition (variant name) -> display name
DISPLAY_CONDITIONS = DISPLAYS.conditions


def display_path(name):
    """Path of a display output: results/displays/{display}/{name}."""
    return f"{DISPLAYS_DIR}/{{display}}/{name}"


def display_captures(condition):
    """Capture files present for a condition (dropped in by `hapfid capture` or a device).

    The emulator's runs (emu<N>) only with capture.pool_emulated.
    """
    pool = config.get("capture", {}).get("pool_emulated", False)
    return folder_captures(condition, pool_emulated=pool)


def display_targets():
    """Every output of every listed display (estimates only for conditions with captures)."""
    targets = []
    for name in DISPLAY_SCENES:
        base = f"{DISPLAYS_DIR}/{name}"
        targets += [f"{base}/theory.{ext}" for ext in ("pdf", "png", "prov.json")]
        targets += [f"{base}/characterization.{ext}" for ext in ("csv", "json", "prov.json")]
        targets += [f"{base}/margin.{ext}" for ext in ("json", "txt", "html", "prov.json")]
    for condition, name in DISPLAY_CONDITIONS.items():
        if display_captures(condition):
            targets.append(f"{DISPLAYS_DIR}/{name}/measured_{condition}.pdf")
    return targets
