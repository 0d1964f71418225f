"""The project's promises about itself: README commands, CI, pins, the library boundary."""

from __future__ import annotations

import re
import tomllib

import yaml
from conftest import ROOT


def quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```(?:bash|sh)?\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip() and not line.startswith("#")]


def test_quick_start_has_exactly_two_commands_and_ci_runs_the_test_one():
    commands = quick_start_commands()
    assert len(commands) == 2
    reproduce, test = commands
    assert "snakemake" in reproduce and "pytest" in test
    assert test in (ROOT / ".ci" / "run").read_text()


def lock_pins() -> dict[str, str]:
    from packaging.utils import canonicalize_name

    pins = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, sep, version = line.partition("==")
            assert sep and version, f"requirements.lock: {line!r} is not an exact pin"
            pins[canonicalize_name(name)] = version
    return pins


def test_project_declares_ranges_and_the_lock_pins_every_one_within_its_range():
    # A library declares ranges; the pipeline and CI install the exact versions of the lock.
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = lock_pins()
    extras = project["optional-dependencies"]
    declared = list(project["dependencies"])
    declared += [d for k in ("workflow", "test", "fast", "rosbag") for d in extras[k]]
    for spec in declared:
        req = Requirement(spec)
        assert "==" not in spec, f"pyproject.toml: {spec} is an exact pin; declare a range"
        name = canonicalize_name(req.name)
        if name == "hapfid":
            continue
        assert name in pins, f"requirements.lock has no {req.name}; run tools/lock.py"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"requirements.lock pins {req.name}=={pins[name]}, outside pyproject's {spec}"
        )


def test_snakemake_is_an_extra_not_a_library_dependency():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.lower().startswith("snakemake") for d in project["dependencies"])
    assert any(d.startswith("snakemake") for d in project["optional-dependencies"]["workflow"])


def test_installed_environment_is_the_lock():
    # The environment the tests run in (CI: installed from the Quick start) is the locked one,
    # and the lock lists nothing this environment does not need (tools/lock.py --check).
    import subprocess
    import sys

    run = subprocess.run([sys.executable, str(ROOT / "tools" / "lock.py"), "--check"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_quick_start_and_environment_yml_install_from_the_lock():
    for command in quick_start_commands():
        assert "-c requirements.lock" in command, command
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert "-c requirements.lock" in pip


def test_release_files_exist_and_agree_with_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "MIT License" in (ROOT / "LICENSE").read_text() and project["license"]["text"] == "MIT"
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["version"] == project["version"] and citation["license"] == "MIT"
    assert citation["references"][0]["doi"] == "10.1109/TOH.2015.2457438"
    assert (ROOT / "src" / "hapfid" / "py.typed").exists()
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in pyproject["tool"]["setuptools"]["package-data"]["hapfid"]
    assert (ROOT / "CHANGELOG.md").read_text().startswith("# Changelog")


def test_library_never_imports_snakemake():
    for path in (ROOT / "src" / "hapfid").rglob("*.py"):
        text = path.read_text()
        assert not re.search(r"^\s*(import|from)\s+snakemake", text, re.M), path


def test_every_config_key_has_description_and_default():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())

    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            assert "description" in sub, f"{path}.{key} has no description"
            assert "default" in sub, f"{path}.{key} has no default"
            walk(sub, f"{path}.{key}")

    walk(schema, "config")


def test_every_module_declares_its_public_api_and_documents_it():
    import importlib
    import inspect
    import pkgutil

    import hapfid

    for info in pkgutil.walk_packages(hapfid.__path__, "hapfid."):
        module = importlib.import_module(info.name)
        assert hasattr(module, "__all__"), f"{info.name} has no __all__"
        for name in module.__all__:
            obj = getattr(module, name)  # AttributeError if __all__ names something missing
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert (obj.__doc__ or "").strip(), f"{info.name}.{name} has no docstring"
