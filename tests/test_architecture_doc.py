"""docs/architecture.md matches the tree: every module it names exists, every module of the
packages is named, and the import rules it states are tests/test_layers.py's."""
import ast
import re

import test_layers as layers
from conftest import REPO

DOC = (REPO / "docs" / "architecture.md").read_text()
TOPS = "fvm|rev_yade|p2psand|studies|peers"
PATH = re.compile(rf"\b(?:{TOPS}|tests|scripts)/(?:[\w.]+|/|\{{[\w,]+\}})*")
DOTTED = re.compile(rf"(?<![\w./])(?:{TOPS})(?:\.\w+)+")
UNNAMED = {   # modules the doc need not name, and why
    "fvm.__main__": "`python -m fvm`: calls fvm.app.cli",
    "rev_yade.workers.__main__": "`python -m rev_yade.workers <backend>`: the doc names the command",
}


def expand(path: str) -> list[str]:
    """``a/{b,c}`` -> ``a/b``, ``a/c``; a trailing dot (end of sentence) dropped."""
    m = re.search(r"\{([\w,]+)\}", path)
    if not m:
        return [path.rstrip(".")]
    return [q for w in m[1].split(",") for q in expand(path[:m.start()] + w + path[m.end():])]


def top_names(module: str) -> set[str]:
    """Names a module defines or imports at its top level."""
    out = set()
    for node in ast.parse(layers.MODULES[module].read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            out |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out |= {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}
    return out


def resolve(dotted: str) -> str | None:
    """The module a dotted name is or lives in (``fvm.app.checkpoint.Rewinds``), None if none."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        module = ".".join(parts[:k])
        if module in layers.MODULES:
            return module if k == len(parts) or parts[k] in top_names(module) else None
    return None


def path_module(target) -> str | None:
    if target.is_dir():
        target = target / "__init__.py"
    elif target.suffix != ".py":
        target = target.with_suffix(".py")
    return layers.module_name(target) if target.is_file() else None


def named(text: str) -> tuple[set[str], list[str]]:
    """(modules the text names, the names it gives that are not in the tree)."""
    found, missing = set(), []
    for ref in (p for m in PATH.findall(text) for p in expand(m)):
        target = REPO / ref
        if not (target.exists() or target.with_suffix(".py").is_file()):
            missing.append(ref)
        elif (module := path_module(target)) in layers.MODULES:
            found.add(module)
    for ref in (d.rstrip(".") for d in DOTTED.findall(text) if not d.endswith(".md")):   # p2psand.md: a doc
        module = resolve(ref)
        found.add(module) if module else missing.append(ref)
    return found | listed(text), missing


def package_block(text: str) -> str:
    section = text.split("## Packages and who imports whom", 1)[1]
    return section.split("```", 2)[1]


def listed(text: str) -> set[str]:
    """Modules listed in the package tree: ``pkg/  a, b (what b is), sub/{c,d}``."""
    entries, out = re.split(r"^(?=\S)", package_block(text), flags=re.M), set()
    for entry in filter(None, entries):
        head, _, body = entry.partition(" ")
        while re.search(r"\([^()]*\)", body):
            body = re.sub(r"\([^()]*\)", "", body)
        for word in (w for token in re.findall(r"[\w/]+(?:\{[\w,]+\})?", body) for w in expand(token)):
            module = (head.strip("/") + "/" + word).replace("/", ".")
            if module in layers.MODULES or module + ".__init__" in layers.MODULES:
                out.add(module)
    return out


def test_every_module_the_doc_names_exists():
    assert not named(DOC)[1], f"docs/architecture.md names what is not in the tree: {named(DOC)[1]}"


def test_a_doc_naming_a_missing_module_fails():
    text = DOC + "\n`fvm/core/solver.py`, `rev_yade.rev.Rev`, `fvm.material.schema.nothing`\n"
    assert named(text)[1] == ["fvm/core/solver.py", "rev_yade.rev.Rev", "fvm.material.schema.nothing"]


def test_every_module_is_named():
    found = named(DOC)[0]
    unnamed = sorted(m for m in layers.MODULES if m not in found and m not in UNNAMED
                     and not layers.MODULES[m].name == "__init__.py")
    assert not unnamed, f"modules docs/architecture.md does not name: {unnamed}"
    assert set(UNNAMED) <= set(layers.MODULES), "UNNAMED lists a module that is gone"


def table_rows(text: str) -> list[tuple[str, str]]:
    rows = re.findall(r"^\| (`[^|]+`) \| ([^|]+) \|$", text, flags=re.M)
    return [(who.strip(), may.strip()) for who, may in rows]


def test_the_layer_order_is_test_layers():
    order = re.search(r"fvm's layers come in the order ([\w, ]+);", DOC)[1].split(", ")
    assert tuple(order) == layers.FVM_LAYERS
    rows = [(who.strip("`").split(".")[1], may) for who, may in table_rows(DOC) if who.startswith("`fvm.")]
    assert tuple(w for w, _ in rows) == layers.FVM_LAYERS
    for i, (who, may) in enumerate(rows):
        below = set(re.findall(r"`fvm\.(\w+)`", may))
        assert below == set(layers.FVM_LAYERS[:i]) or "before it" in may or "everything" in may, who


def test_the_engine_rules_are_test_layers():
    (may,) = [m for who, m in table_rows(DOC) if who.startswith("`p2psand/`")]
    assert tuple(re.findall(r"`(fvm[\w.]*)` only", may)) == layers.ENGINE_FVM
    assert dict(re.findall(r"`([\w.]+)` also `([\w.]+)`", may)) == {
        m: extra for m, (extra,) in layers.ENGINE_EXTRA.items()}
    importers = re.search(r"YADE imported only in ([^;|]+)", may)[1]
    assert tuple("rev_yade." + n for n in re.findall(r"`([\w.]+)`", importers)) == layers.YADE_IMPORTERS


def test_nothing_imports_the_studies_in_both():
    unimported = [who.strip("`/") for who, may in table_rows(DOC) if "nothing of theirs imports it" in may]
    assert tuple(unimported) == layers.NOT_IMPORTED
