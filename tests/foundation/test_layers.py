"""The layers point one way: schemas <- sge (framework) <- services, sim_bridge <- app, bench.

Read from the source (every import statement, at any depth, and ``"package.module:Class"``
references), so an upward arrow fails here even where it is imported lazily.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAYER = {"schemas": 0, "sge": 1, "services": 2, "sim_bridge": 2, "app": 3, "bench": 3}
SIDEWAYS_ALLOWED = {("app", "bench"), ("bench", "app")}
TRANSPORT_MODULE = "sge.bus.session"  # the one module below the application that imports zenoh
REFERENCE = re.compile(r"^([a-z_]+(?:\.[a-z_]+)+)(?::[A-Za-z_]+)?$")


def modules() -> dict[str, Path]:
    found = {}
    for package in LAYER:
        for path in sorted((REPO / package).rglob("*.py")):
            found[".".join(path.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")] = path
    return found


def imports(path: Path) -> set[str]:
    """Module names this file imports or names as a string reference."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and (m := REFERENCE.match(node.value)):
            if m.group(1).split(".")[0] in LAYER:
                out.add(m.group(1))
    return out


def arrows() -> list[tuple[str, str]]:
    return [(module, target) for module, path in modules().items() for target in sorted(imports(path))]


def upward(module: str, target: str) -> bool:
    source, dest = module.split(".")[0], target.split(".")[0]
    if dest not in LAYER or source == dest or (source, dest) in SIDEWAYS_ALLOWED:
        return False
    return LAYER[dest] >= LAYER[source]


def test_no_arrow_points_up_or_sideways():
    wrong = [f"{m} -> {t}" for m, t in arrows() if upward(m, t)]
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_a_service_imports_no_other_service():
    wrong = [f"{m} -> {t}" for m, t in arrows()
             if m.startswith("services.") and t.startswith("services.") and m.split(".")[1] != t.split(".")[1]]
    assert not wrong, "\n".join(wrong)


def test_only_the_session_module_imports_zenoh_below_the_application():
    importers = {m for m, t in arrows() if t.split(".")[0] == "zenoh" and LAYER[m.split(".")[0]] < LAYER["app"]}
    assert importers == {TRANSPORT_MODULE}


@pytest.mark.parametrize("module,target,expected", [
    ("sge.node", "services.sampler.core", True),
    ("services.sampler.node", "sim_bridge.world", True),
    ("schemas.codec", "sge.bus", True),
    ("sim_bridge.node", "sge.node", False),
    ("app.cli", "bench.cli", False),
    ("services.planner.core", "schemas.voxels", False),
])
def test_the_rule_itself(module, target, expected):
    assert upward(module, target) is expected


def test_every_module_below_the_application_imports_with_zenoh_unimportable():
    """Cores, configs and nodes run without the transport: zenoh is only loaded by the runtime."""
    names = [m for m in modules() if LAYER[m.split(".")[0]] < LAYER["app"]
             and m != TRANSPORT_MODULE and m.split(".")[-1] != "__main__" and m not in ("sge.router", "sge.health")]
    assert any(m.endswith(".core") for m in names) and "sge.settings" in names
    script = (
        "import importlib, sys\n"
        "sys.modules['zenoh'] = None  # any import of zenoh now raises ImportError\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "assert 'zenoh' not in {m.split('.')[0] for m, v in sys.modules.items() if v is not None}\n"
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
