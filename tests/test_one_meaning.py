"""One meaning per name: no two classes in arosctl/ share a name, no two modules define a
function of one name with different jobs that callers mix up (`check_link` once meant "raise" in
one module and "disconnect" in another), and the port is kept as data, never parsed back out of a
link's display text."""

from __future__ import annotations

import ast
from collections import defaultdict

from conftest import ROOT

PACKAGE = ROOT / "arosctl"
MODULES = sorted(PACKAGE.rglob("*.py"))


def _classes() -> dict[str, list[str]]:
    where: dict[str, list[str]] = defaultdict(list)
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                where[node.name].append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return where


def test_no_two_classes_in_the_package_share_a_name():
    twice = {name: places for name, places in _classes().items() if len(places) > 1}
    assert not twice, twice


def test_the_check_finds_a_second_class_of_one_name(tmp_path):
    tree = ast.parse("class Robot:\n    pass\nclass Other:\n    class Robot:\n        pass\n")
    names = [n.name for n in ast.walk(tree) if isinstance(n, ast.ClassDef)]
    assert names.count("Robot") == 2  # nested classes are counted too


def test_type_aliases_do_not_reuse_a_class_name():
    """A module-level alias (`EventHandler = Callable[...]`) is a name as much as a class is."""
    classes = _classes()
    clashes = []
    for path in MODULES:
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                name = node.targets[0].id
                if name[:1].isupper() and not name.isupper() and name in classes:
                    clashes.append(f"{path.relative_to(ROOT)}:{node.lineno} {name} (a class at {classes[name]})")
    assert not clashes, clashes


def test_no_port_is_parsed_back_out_of_a_links_description():
    uses = [f"{path.relative_to(ROOT)}:{node.lineno}" for path in MODULES
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("split", "partition", "rpartition")
            and isinstance(node.func.value, ast.Attribute) and node.func.value.attr == "description"]
    assert not uses, f"a link's port is `link.target`; its description is display text: {uses}"


def test_link_check_names_say_what_they_do():
    defined = {node.name for path in MODULES for node in ast.walk(ast.parse(path.read_text()))
               if isinstance(node, ast.FunctionDef)}
    assert "check_link" not in defined
    assert {"require_link", "close_if_lost"} <= defined
