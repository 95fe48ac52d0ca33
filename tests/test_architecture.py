"""The one dependency rule of design.md, checked on the source."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = {"vehicle_model", "sitl", "autonomy", "scenarios"}
FORBIDDEN = {
    "vehicle_model": {"sitl", "autonomy", "scenarios"},
    "autonomy": {"sitl", "vehicle_model", "scenarios"},
    "sitl": {"autonomy", "scenarios"},
}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found & OURS


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_respect_the_rule(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no sources found for {package}"
    bad = {str(f.relative_to(ROOT)): sorted(imported_packages(f) & FORBIDDEN[package]) for f in files}
    bad = {k: v for k, v in bad.items() if v}
    assert not bad, f"{package} must not import {sorted(FORBIDDEN[package])}: {bad}"


def test_checker_sees_a_violation(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("import numpy\nfrom sitl.autopilot import Autopilot\nfrom . import local\n")
    assert imported_packages(f) == {"sitl"}


def top_level_imports(path: Path) -> set[str]:
    """The modules of ours a file imports when it is loaded (not inside functions)."""
    tree = ast.parse(path.read_text(), str(path))
    found = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
    return {name for name in found if name.split(".")[0] in OURS}


def test_the_dispatcher_loads_only_the_boat_app():
    """``osl mission`` goes through scenarios.cli: at load time it may import autonomy only."""
    assert {name.split(".")[0] for name in top_level_imports(ROOT / "scenarios" / "cli.py")} == {"autonomy"}


def test_osl_mission_loads_no_simulator_module(tmp_path):
    """Parse and validate a mission's arguments (everything short of connecting) in a fresh process."""
    import json
    import subprocess
    import sys

    code = ("import json, sys; from scenarios.cli import build_parser; "
            "build_parser(boat_only=True).parse_args(['mission', '--field', 'mondego', '--exclusion', '40.2,-8.4,2']);"
            "import autonomy.app.mission, autonomy.mavsdk_vehicle, autonomy.ezo_sensor, autonomy.search; "
            "print(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout)
    assert not [m for m in loaded if m.split(".")[0] in ("sitl", "vehicle_model")]
    assert [m for m in loaded if m.split(".")[0] == "scenarios"] == ["scenarios", "scenarios.cli"]
