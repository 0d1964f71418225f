# Shared helpers: the release directory and the library's version.
import hapfid

RELEASE = config["release"] or hapfid.__version__
OUT = f"results/{RELEASE}"


def out(name):
    """Path of an output under the release directory."""
    return f"{OUT}/{name}"
