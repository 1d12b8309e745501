"""The package's shape, read from its source: what the layout promises stays true.

Two rules of architecture.md that no linter checks for us (the layer order is checked by
``lint-imports``, see pyproject.toml):

* no module of stiffchain uses a private name (leading underscore) of another module: not by
  ``from m import _x`` (absolute or relative), not by ``import m`` and then ``m._x``;
* every subpackage's ``__init__`` says what it offers in ``__all__``, and every name listed there
  is bound in that ``__init__``.

The checks read the files with :mod:`ast` and import nothing, so a module that warns or is slow
to import cannot hide a violation. Each check is also run on a small made-up package that breaks
it, so that a checker that finds nothing is noticed.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import stiffchain

PACKAGE = "stiffchain"
SOURCE = Path(__file__).resolve().parents[1] / "src" / PACKAGE
ROOT = SOURCE if SOURCE.is_dir() else Path(stiffchain.__file__).resolve().parent
SELF_NAMES = ("self", "cls")  # the instance and class names of methods, by convention


def module_name(path: Path, root: Path, package: str = PACKAGE) -> str:
    """Dotted name of the module in ``path`` (a package's ``__init__`` is the package)."""
    parts = [package, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path, package: str = PACKAGE) -> dict[str, Path]:
    """Every module of the package under ``root``, by dotted name."""
    return {module_name(path, root, package): path for path in sorted(root.rglob("*.py"))}


def is_private(name: str) -> bool:
    """A leading underscore that is not a dunder (``__version__``, ``__all__`` are public)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def resolve(node: ast.ImportFrom, importer: str, is_package: bool) -> str:
    """The absolute module name an ``ImportFrom`` reads from (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def private_uses(root: Path, package: str = PACKAGE) -> list[str]:
    """Every use of another module's private name inside the package, as readable lines."""
    known = modules(root, package)
    found: list[str] = []
    for name, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        aliases: dict[str, str] = {}  # local name -> package module it stands for
        where = f"{path.relative_to(root.parent)}"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                source = resolve(node, name, is_package)
                if source != package and not source.startswith(package + "."):
                    continue
                for part in source.split("."):
                    if is_private(part):
                        found.append(f"{where}:{node.lineno}: from {source} (a private module)")
                        break
                for alias in node.names:
                    if is_private(alias.name) and source != name:
                        found.append(f"{where}:{node.lineno}: {alias.name} from {source}")
                    if f"{source}.{alias.name}" in known:
                        aliases[alias.asname or alias.name] = f"{source}.{alias.name}"
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith(package + ".") or alias.name == package:
                        if any(is_private(part) for part in alias.name.split(".")):
                            found.append(f"{where}:{node.lineno}: import {alias.name} (a private module)")
                        aliases[alias.asname or alias.name.split(".")[0]] = (
                            alias.name if alias.asname else package
                        )
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and is_private(node.attr)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and aliases[node.value.id] != name
            ):
                found.append(f"{where}:{node.lineno}: {aliases[node.value.id]}.{node.attr}")
    return found


def private_members(tree: ast.Module) -> set[str]:
    """Private names a module gives its classes: methods and attributes in a class body, and
    ``self._x = ...`` / ``cls._x = ...`` assignments."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                    names.add(item.name)
                elif isinstance(item, ast.Assign | ast.AnnAssign):
                    targets = item.targets if isinstance(item, ast.Assign) else [item.target]
                    names.update(t.id for t in targets if isinstance(t, ast.Name))
        elif (
            isinstance(node, ast.Attribute)
            and isinstance(node.ctx, ast.Store)
            and isinstance(node.value, ast.Name)
            and node.value.id in SELF_NAMES
        ):
            names.add(node.attr)
    return {name for name in names if is_private(name)}


def private_member_uses(root: Path, package: str = PACKAGE) -> list[str]:
    """Every ``obj._name`` in a module where ``_name`` is a private member of another module's
    class and of none of its own (``self._x`` and ``cls._x`` are always the module's own)."""
    trees = {
        name: ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for name, path in modules(root, package).items()
    }
    members = {name: private_members(tree) for name, tree in trees.items()}
    found: list[str] = []
    for name, tree in trees.items():
        elsewhere = set().union(*(m for other, m in members.items() if other != name)) - members[name]
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and node.attr in elsewhere
                and not (isinstance(node.value, ast.Name) and node.value.id in SELF_NAMES)
            ):
                where = modules(root, package)[name].relative_to(root.parent)
                found.append(f"{where}:{node.lineno}: .{node.attr} (a private member of another module)")
    return found


def bound_names(tree: ast.Module) -> set[str]:
    """Names a module binds at its top level (imports, definitions, assignments)."""
    names: set[str] = set()
    body = list(tree.body)
    for node in tree.body:  # a lazy package (PEP 562) names its imports under `if TYPE_CHECKING:`
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            body.extend(node.body)
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
    return names


def declared_all(tree: ast.Module) -> list[str] | None:
    """The literal ``__all__`` of a module, or None when it has none."""
    for node in tree.body:
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        else:
            continue
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            assert isinstance(value, ast.List | ast.Tuple), "__all__ must be a literal list"
            return [ast.literal_eval(item) for item in value.elts]
    return None


def public_face_problems(root: Path, package: str = PACKAGE) -> list[str]:
    """Subpackages without ``__all__``, and ``__all__`` entries their ``__init__`` does not bind."""
    problems: list[str] = []
    for init in sorted(root.rglob("__init__.py")):
        where = f"{init.relative_to(root.parent)}"
        tree = ast.parse(init.read_text(encoding="utf-8"), filename=str(init))
        listed = declared_all(tree)
        if listed is None:
            problems.append(f"{where}: no __all__")
            continue
        missing = sorted(set(listed) - bound_names(tree))
        if missing:
            problems.append(f"{where}: __all__ names what it does not bind: {', '.join(missing)}")
    return problems


# --- the package itself -------------------------------------------------------------------------


def test_the_source_is_found() -> None:
    assert len(modules(ROOT)) > 20
    assert {"stiffchain.model", "stiffchain.mechanics", "stiffchain.cli"} <= set(modules(ROOT))


def test_no_module_uses_a_private_name_of_another() -> None:
    found = private_uses(ROOT)
    assert not found, f"{len(found)} private names used across modules:\n" + "\n".join(found)


def test_no_module_calls_a_private_member_of_another_modules_class() -> None:
    found = private_member_uses(ROOT)
    assert not found, f"{len(found)} private members used across modules:\n" + "\n".join(found)


def test_every_subpackage_declares_its_public_face() -> None:
    problems = public_face_problems(ROOT)
    assert not problems, "\n".join(problems)


# --- the checkers catch what they are for -------------------------------------------------------

BROKEN = {
    "__init__.py": "",
    "core/__init__.py": '__all__ = ["solve", "gone"]\nfrom fake.core.solver import solve\n',
    "core/solver.py": (
        "def solve() -> None: ...\ndef _step() -> None: ...\n_TOL = 1e-9\n"
        "class Box:\n    def _peek(self) -> None: ...\n\nBox()._peek()\n"
    ),
    "core/_hidden.py": "X = 1\n",
    "app/__init__.py": "",
    "app/absolute.py": "from fake.core.solver import _step\n",
    "app/relative.py": "from ..core.solver import _TOL\n",
    "app/attribute.py": "import fake.core.solver as s\n\nY = s._TOL\n",
    "app/module.py": "from fake.core import solver\n\nZ = solver._step\n",
    "app/hidden.py": "from fake.core._hidden import X\n",
    "app/member.py": "from fake.core.solver import Box\n\nV = Box()._peek()\n",
    "app/fine.py": "from fake.core.solver import solve\nfrom fake import __doc__\n_own = 1\nW = _own\n",
}


@pytest.fixture
def broken(tmp_path: Path) -> Path:
    root = tmp_path / "fake"
    for name, text in BROKEN.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_private_uses_are_found_in_every_spelling(broken: Path) -> None:
    found = "\n".join(private_uses(broken, "fake"))
    for path in ("absolute", "relative", "attribute", "module", "hidden"):
        assert f"app/{path}.py" in found, path
    assert "fine.py" not in found
    assert "core/solver.py" not in found  # a module may use its own private names


def test_private_members_of_another_modules_class_are_found(broken: Path) -> None:
    found = "\n".join(private_member_uses(broken, "fake"))
    assert "app/member.py:3: ._peek" in found
    assert "core/solver.py" not in found  # a module may call its own classes' private members


def test_missing_public_faces_are_found(broken: Path) -> None:
    problems = "\n".join(public_face_problems(broken, "fake"))
    assert "fake/__init__.py: no __all__" in problems and "fake/app/__init__.py: no __all__" in problems
    assert "does not bind: gone" in problems
