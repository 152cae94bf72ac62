"""Who may import whom (docs/architecture.md): fvm's layers in order, no import cycle between
project modules, the engines only through fvm.material, no private names across modules, the
studies above everything (nothing imports them) and a package of their own (no sys.path)."""
import ast
from pathlib import Path

import pytest

from conftest import REPO

PACKAGES = ("fvm", "p2psand", "rev_yade", "peers", "studies")
FVM_LAYERS = ("material", "core", "spec", "site", "lab", "io", "app")   # each may import the ones before it
ENGINE_FVM = ("fvm.material",)              # the only part of fvm the engines import ...
ENGINE_EXTRA = {"rev_yade.testing": ("fvm.lab",)}   # ... but for these
YADE_IMPORTERS = ("rev_yade.dem.yadeenv",)      # the others reach YADE through yadeenv.load()
NOT_IMPORTED = ("studies",)                 # by any other package


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py")}


def imports(name: str) -> list[tuple[str, list[str]]]:
    """(imported module, names taken from it) for every import statement of module ``name``,
    at any depth (function-level imports count), relative imports resolved."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names = [a.name for a in node.names]
            subs = [f"{base}.{n}" for n in names if f"{base}.{n}" in MODULES]
            out += [(s, []) for s in subs] if subs else [(base, names)]
    return out


def project_edges() -> dict[str, set[str]]:
    return {m: {t for t, _ in imports(m) if t in MODULES and t != m} for m in MODULES}


def test_no_import_cycle_between_project_modules():
    edges, state, stack = project_edges(), {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == "open":
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in sorted(MODULES):
        if m not in state:
            visit(m)


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return len(FVM_LAYERS)    # fvm itself and `python -m fvm`: above every layer
    return FVM_LAYERS.index(parts[1])


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("fvm")))
def test_fvm_layers_import_only_the_layers_below(module):
    for target, _ in imports(module):
        top = target.split(".")[0]
        assert top not in ("p2psand", "rev_yade", "peers", "studies", "yade"), f"{module} imports {target}"
        if top == "fvm" and target != "fvm":
            assert layer(target) <= layer(module), f"{module} imports {target}, a layer above it"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith(("p2psand", "rev_yade"))))
def test_engines_use_fvm_only_through_its_material_layer(module):
    allowed = ENGINE_FVM + ENGINE_EXTRA.get(module, ())
    for target, _ in imports(module):
        if target.split(".")[0] == "fvm":
            assert target.startswith(allowed), f"{module} imports {target}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_yade_is_imported_only_by_yadeenv(module):
    if module not in YADE_IMPORTERS:
        assert not [t for t, _ in imports(module) if t.split(".")[0] == "yade"], f"{module} imports yade"


def test_no_private_names_imported_across_modules():
    bad = [(m, t, n) for m in MODULES for t, names in imports(m) for n in names
           if n.startswith("_") and not n.startswith("__")]
    assert not bad, bad


@pytest.mark.parametrize("module", sorted(MODULES))
def test_nothing_imports_the_studies(module):
    for target, _ in imports(module):
        top = target.split(".")[0]
        assert top not in NOT_IMPORTED or module.split(".")[0] == top, f"{module} imports {target}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("studies")))
def test_the_studies_are_a_package(module):
    """No sys.path edits, and a study imports another as ``studies.X`` (or ``.X``), not as a script's neighbour."""
    tree = ast.parse(MODULES[module].read_text())
    edits = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "path"
             and isinstance(n.value, ast.Name) and n.value.id == "sys"]
    assert not edits, f"{module} touches sys.path (lines {edits})"
    studies = {m.split(".")[1] for m in MODULES if m.count(".") == 1 and m.startswith("studies.")}
    for target, _ in imports(module):
        assert target.split(".")[0] not in studies, f"{module} imports {target} as a top-level module"
