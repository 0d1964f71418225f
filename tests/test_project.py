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


def pinned(spec: str) -> str:
    name, _, version = spec.partition("==")
    assert version, f"{spec} is not pinned with =="
    return f"{name.lower()}=={version}"


def test_dependencies_pinned_and_environment_yml_has_the_same_pins():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = {pinned(d) for d in project["dependencies"]}
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert {pinned(p) for p in pip if not p.startswith("-e")} == pins
    for extra in project["optional-dependencies"].values():
        for dep in extra:
            pinned(dep)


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
