"""The import graph of analysis/, parsed statically (ast; imports inside functions included): no
circle, no compute module that imports a render module (matplotlib, figures, reports), render
modules imported only by a study's __main__ (or by other render modules), no sibling import inside
a function, no module `__getattr__` and no module imported by name from a string."""
import ast
from pathlib import Path

from conftest import REPO

PACKAGE = "analysis"
#: modules that render (markdown or figures) by their name; any module importing matplotlib renders too
RENDER_NAMES = ("render", "report", "index", "figures", "figure", "snapshots", "shear_plot", "page")


def module_name(path, root=REPO):
    """'analysis.alpha.fitting' for analysis/alpha/fitting.py, 'analysis.alpha' for its __init__.py."""
    parts = list(Path(path).relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root=REPO, package=PACKAGE):
    """{module name: path} of every .py file of the package."""
    return {module_name(p, root): p for p in sorted((Path(root) / package).rglob("*.py"))}


def _targets(node, name, is_package, known):
    """The package modules an Import / ImportFrom node of module `name` names."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = name.split(".") if is_package else name.split(".")[:-1]
    if node.level:
        base = base[:len(base) - (node.level - 1)]
        prefix = ".".join(base + ([node.module] if node.module else []))
    else:
        prefix = node.module or ""
    out = []
    for alias in node.names:
        sub = f"{prefix}.{alias.name}"
        out.append(sub if sub in known else prefix)    # `from pkg import module` names the module
    return out


def import_graph(root=REPO, package=PACKAGE):
    """(edges, facts): edges {module: {imported package module: [line, ...]}}; facts per module:
    'matplotlib' (imports it), 'local' ([(line, target)] package imports inside a function),
    'getattr' (defines a module-level __getattr__), 'by_name' (lines that call import_module /
    __import__)."""
    mods = modules(root, package)
    edges, facts = {}, {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        is_package = path.name == "__init__.py"
        out, info = {}, {"matplotlib": False, "local": [], "by_name": [],
                         "getattr": any(isinstance(n, ast.FunctionDef) and n.name == "__getattr__" for n in tree.body)}
        functions = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
        inside = {id(n) for f in functions for n in ast.walk(f) if n is not f}
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                fn = node.func
                called = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", None)
                if called in ("import_module", "__import__"):
                    info["by_name"].append(node.lineno)
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _targets(node, name, is_package, mods):
                if target.split(".")[0] == "matplotlib":
                    info["matplotlib"] = True
                if target in mods and target != name:
                    out.setdefault(target, []).append(node.lineno)
                    if id(node) in inside:
                        info["local"].append((node.lineno, target))
        edges[name], facts[name] = out, info
    return edges, facts


def with_packages(edges):
    """The edges plus what Python runs on the way: importing a.b.c runs a/__init__ and a/b/__init__."""
    out = {}
    for name, targets in edges.items():
        full = set(targets)
        for t in targets:
            parts = t.split(".")
            full.update(".".join(parts[:i]) for i in range(1, len(parts)))
        full.discard(name)
        out[name] = full
    return out


def closure(edges, start):
    """Every module importing `start` runs (its own packages' __init__ and theirs included)."""
    full = with_packages(edges)
    parts = start.split(".")
    todo = [start] + [".".join(parts[:i]) for i in range(1, len(parts))]
    seen = set()
    while todo:
        m = todo.pop()
        if m in seen or m not in full:
            continue
        seen.add(m)
        todo.extend(full[m])
    return seen


def circles(edges):
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def is_render(name, facts):
    return name.rsplit(".", 1)[-1] in RENDER_NAMES or facts[name]["matplotlib"]


def is_entry(name):
    return name.rsplit(".", 1)[-1] == "__main__"


GRAPH = import_graph()


def test_the_parse_sees_the_package():
    edges, facts = GRAPH
    assert {"analysis.core.records", "analysis.alpha.fitting", "analysis.transition.compute",
            "analysis.__main__"} <= set(edges)
    assert "analysis.alpha.fitting" in edges["analysis.transition.compute"]
    assert facts["analysis.core.figure"]["matplotlib"]


def test_no_import_circle():
    assert circles(GRAPH[0]) == []


def test_a_circle_is_found():
    assert circles({"a": {"b": [1]}, "b": {"c": [2]}, "c": {"a": [3]}, "d": {"a": [4]}}) == [["a", "b", "c"]]


def test_no_compute_module_imports_a_render_module_or_matplotlib():
    """Neither directly nor through what it imports (its packages' __init__ included)."""
    edges, facts = GRAPH
    bad = {}
    for name in edges:
        if is_render(name, facts) or is_entry(name):
            continue
        pulled = sorted(m for m in closure(edges, name) if m in facts and is_render(m, facts))
        if pulled:
            bad[name] = pulled
    assert bad == {}


def test_render_modules_are_imported_only_by_an_entry_or_another_renderer():
    edges, facts = GRAPH
    bad = [(name, target) for name, targets in edges.items() for target in targets
           if is_render(target, facts) and not (is_render(name, facts) or is_entry(name))]
    assert bad == []


def test_no_sibling_import_inside_a_function():
    edges, facts = GRAPH
    assert {name: f["local"] for name, f in facts.items() if f["local"]} == {}


def test_no_module_getattr_and_no_import_by_name():
    edges, facts = GRAPH
    assert [name for name, f in facts.items() if f["getattr"]] == []
    assert {name: f["by_name"] for name, f in facts.items() if f["by_name"]} == {}


def test_the_fits_pull_in_neither_matplotlib_nor_the_scene_modules():
    """`import analysis.alpha.fitting` runs only the core and the alpha package's compute modules."""
    edges, facts = GRAPH
    pulled = closure(edges, "analysis.alpha.fitting")
    assert not any(is_render(m, facts) for m in pulled if m in facts), sorted(pulled)
    assert pulled <= {"analysis", "analysis.core", "analysis.core.paper", "analysis.core.records",
                      "analysis.core.output", "analysis.alpha", "analysis.alpha.fitting",
                      "analysis.alpha.observable"}, sorted(pulled)


#: the files allowed to change sys.path: the scripts plain `yade -x` runs (its path starts at /usr/bin),
#: and the analysis' one door to yade_scripts/ (yade_scripts/README.md, "How the modules find each other")
PATH_SETTERS = {"yade_scripts/silo.py", "yade_scripts/silo_mpi.py", "yade_scripts/shear_box.py",
                "yade_scripts/two_spheres.py", "analysis/core/records.py"}


def sys_path_setters(root=REPO, folders=("analysis", "bench", "fracosc", "yade_scripts")):
    """Files (relative to root) outside tests/ whose code calls sys.path.insert / append / extend."""
    found = set()
    for folder in folders:
        for path in sorted((Path(root) / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                f = node.func if isinstance(node, ast.Call) else None
                if (isinstance(f, ast.Attribute) and f.attr in ("insert", "append", "extend")
                        and isinstance(f.value, ast.Attribute) and f.value.attr == "path"
                        and isinstance(f.value.value, ast.Name) and f.value.value.id == "sys"):
                    found.add(str(path.relative_to(root)))
    return found


def test_only_the_yade_entry_points_and_the_records_reader_touch_sys_path():
    # bench/fracosc_speed.py loads an older fracosc from a temporary folder: a baseline, not a path header
    assert sys_path_setters() - {"bench/fracosc_speed.py"} == PATH_SETTERS


def test_a_new_path_header_is_seen(tmp_path):
    (tmp_path / "analysis").mkdir()
    (tmp_path / "analysis" / "x.py").write_text("import sys\nsys.path.insert(0, 'y')\n")
    assert sys_path_setters(tmp_path, ("analysis",)) == {"analysis/x.py"}
