"""The layers, read from the source: imports point down only (ui -> cli included; no two packages
import each other, links and sim neither), nothing above `links/` asks a link what kind it is, and
only the two sessions of `protocol/` (client and server side) change a session's phase."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import arosctl

ROOT = Path(arosctl.__file__).parent
MODULES = sorted(p for p in ROOT.rglob("*.py"))

# Lowest first. A module may import its own package and any lower rank, never one of its own rank.
# links/ is below sim/: the simulator's server accepts clients through links.listen, and sim://
# (sim/protocol_sim.py) is joined to the links by the runtime, above both.
RANKS = {
    "protocol": 0,
    "errors": 1, "render": 1,
    "io": 2, "maps": 2,
    "sniffing": 3, "trajectory": 3, "links": 3, "route": 3,
    "sim": 4,
    "runtime": 5,
    "ui": 6, "plotting": 6, "api": 6, "serve": 6,
    "cli": 7,
    "docgen": 8, "__main__": 8,
}


def layer_of(module: str) -> str | None:
    """`arosctl.X.y` -> "X" (None for the package root, which only carries the version)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "arosctl" else None


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _type_checking_only(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every arosctl import that runs (type-checking-only blocks left out)."""
    tree = ast.parse(path.read_text(), str(path))
    skip = {id(n) for block in ast.walk(tree) if _type_checking_only(block) for n in ast.walk(block)}
    here = module_name(path).split(".")
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("arosctl")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = here[: len(here) - node.level + (1 if path.name == "__init__.py" else 0)]
                base = ".".join(package + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.startswith("arosctl"):
                out += [(node.lineno, f"{base}.{a.name}" if base == "arosctl" else base) for a in node.names]
    return out


def upward_imports(path: Path) -> list[str]:
    me = layer_of(module_name(path))
    if me is None:
        return []
    bad = []
    for line, target in imports_of(path):
        them = layer_of(target)
        if them is None or them == me or them not in RANKS:
            continue
        if RANKS[them] >= RANKS[me]:
            bad.append(f"{path.relative_to(ROOT.parent)}:{line} ({me}) imports {target} ({them})")
    return bad


def test_every_layer_is_ranked():
    layers = {layer_of(module_name(p)) for p in MODULES} - {None}
    assert layers <= set(RANKS), f"give these a rank: {sorted(layers - set(RANKS))}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_point_down(path):
    bad = upward_imports(path)
    assert not bad, "imports that run back up:\n" + "\n".join(bad)


def upward_imports_of_sample(tmp_path: Path, package: str, text: str) -> list[str]:
    """What the check says of a file `arosctl/PACKAGE/bad.py` holding `text`, in a tree of its own."""
    global ROOT
    sample = tmp_path / "arosctl" / package / "bad.py"
    sample.parent.mkdir(parents=True)
    sample.write_text(text)
    saved, ROOT = ROOT, tmp_path / "arosctl"
    try:
        return upward_imports(sample)
    finally:
        ROOT = saved


def test_the_import_check_catches_ui_importing_cli(tmp_path):
    assert upward_imports_of_sample(tmp_path, "ui", "def f():\n    from arosctl.cli.batch import run_line\n") == [
        "arosctl/ui/bad.py:2 (ui) imports arosctl.cli.batch (cli)"]


def test_links_and_the_simulator_do_not_import_each_other(tmp_path):
    assert RANKS["links"] < RANKS["sim"] < RANKS["runtime"]
    links = [p for p in MODULES if p.relative_to(ROOT).parts[0] == "links"]
    named = [f"{p.relative_to(ROOT.parent)}:{n.lineno}" for p in links for n in ast.walk(ast.parse(p.read_text()))
             if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value.startswith("arosctl.sim")]
    assert not named, "links/ names the simulator's package (the runtime joins sim:// to the links): " + ", ".join(named)
    assert upward_imports_of_sample(tmp_path, "links", "from arosctl.sim.factory import make_robot\n") == [
        "arosctl/links/bad.py:1 (links) imports arosctl.sim.factory (sim)"]


def _reads_link_kind(tree: ast.AST) -> list[int]:
    return [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "kind"
            and "link" in ast.unparse(n.value).lower()]


def _assigns_phase(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, innermost enclosing function) of every assignment to an attribute named `phase`
    (or `_phase`, a phase kept privately)."""
    found = []

    def visit(node: ast.AST, fn: str) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            fn = node.name
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
        found.extend((t.lineno, fn) for t in targets
                     if isinstance(t, ast.Attribute) and t.attr.lstrip("_") == "phase")
        for child in ast.iter_child_nodes(node):
            visit(child, fn)

    visit(tree, "<module>")
    return found


def test_nothing_above_links_reads_a_links_kind():
    bad = [f"{p.relative_to(ROOT.parent)}:{line}" for p in MODULES if "links" not in p.relative_to(ROOT).parts[:1]
           for line in _reads_link_kind(ast.parse(p.read_text()))]
    assert not bad, "a link describes itself (Link.baud_matters, no_sync_hint); kind read at " + ", ".join(bad)
    assert _reads_link_kind(ast.parse("if self.link.kind == 'serial': pass")) == [1]


SESSIONS = (ROOT / "protocol" / "session.py", ROOT / "protocol" / "server_session.py")
OLD_SERVER_PHASES = {"sync", "ready", "open"}  # the simulator kept its session's phase as these strings


def test_only_the_sessions_change_their_phase():
    bad = [f"{p.relative_to(ROOT.parent)}:{line}" for p in MODULES if p not in SESSIONS
           for line, _fn in _assigns_phase(ast.parse(p.read_text()))]
    assert not bad, "only ClientSession and ServerSession change their phase; assigned at " + ", ".join(bad)
    for session in SESSIONS:
        inside = {fn for _line, fn in _assigns_phase(ast.parse(session.read_text()))}
        assert inside == {"__init__", "_set_phase"}, f"{session.name}: every change goes through _set_phase"
    assert _assigns_phase(ast.parse("def f(r):\n    r.session.phase = 1\n")) == [(2, "f")]
    assert _assigns_phase(ast.parse("def g(self):\n    self._phase = 'open'\n")) == [(2, "g")]


def _phase_strings(tree: ast.AST) -> list[int]:
    """Lines where one of the old phase strings is compared with, or stored in an attribute."""
    lines = []
    for node in ast.walk(tree):
        values = [*node.comparators, node.left] if isinstance(node, ast.Compare) else \
            [node.value] if isinstance(node, ast.Assign) and any(isinstance(t, ast.Attribute) for t in node.targets) \
            else []
        lines += [v.lineno for v in values if isinstance(v, ast.Constant) and v.value in OLD_SERVER_PHASES]
    return lines


def test_the_server_sides_phases_live_only_in_the_server_session():
    server_session = SESSIONS[1]
    named = [f"{p.relative_to(ROOT.parent)}:{n.lineno}" for p in MODULES if p != server_session
             for n in ast.walk(ast.parse(p.read_text()))
             if isinstance(n, (ast.Name, ast.Attribute, ast.alias))
             and (n.id if isinstance(n, ast.Name) else n.attr if isinstance(n, ast.Attribute) else n.name)
             == "ServerPhase"]
    assert not named, "the server side's phase is ServerSession's own (ask is_open / handshake_done): " + \
        ", ".join(named)
    kept = [f"{p.relative_to(ROOT.parent)}:{line}" for p in MODULES if p not in SESSIONS
            for line in _phase_strings(ast.parse(p.read_text()))]
    assert not kept, "a session phase kept as a string outside protocol/: " + ", ".join(kept)
    assert _phase_strings(ast.parse("if self._phase == 'sync':\n    self._phase = 'open'\n")) == [1, 2]


TESTS = Path(__file__).parent
BENCH = TESTS.parent / "bench"
LISTEN = ROOT / "links" / "listen.py"


def _listens_by_hand(tree: ast.AST) -> list[int]:
    """Lines that listen or accept without `links.listen`: a socket's `.listen(…)`, a socket-style
    accept (`conn, peer = s.accept()` or `s.accept()[0]`; `Acceptor.accept` gives one link),
    `os.openpty`/`pty.openpty`, a `create_server`/`start_server`, or `socketserver`."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else \
                node.func.id if isinstance(node.func, ast.Name) else ""
            by_hand = ("openpty", "create_server", "start_server", "start_unix_server")
            if name in by_hand or (name == "listen" and isinstance(node.func, ast.Attribute)):
                found.append(node.lineno)
        pair = node.value if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Tuple) else \
            node.value if isinstance(node, ast.Subscript) else None
        if isinstance(pair, ast.Call) and isinstance(pair.func, ast.Attribute) and pair.func.attr == "accept":
            found.append(node.lineno)
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names]
            if isinstance(node, ast.ImportFrom) and node.module:
                names.append(node.module)
            if "socketserver" in names or "openpty" in names:
                found.append(node.lineno)
    return sorted(set(found))


def test_only_links_listen_accepts_clients():
    """One way to accept a client: the simulator's server, sniff, replay, the tests' robots and the
    benchmarks' all go through `links.listen` (pty.fork, which runs a program on a terminal, is not serving one)."""
    files = [p for p in MODULES if p != LISTEN] + sorted(TESTS.glob("*.py")) + sorted(BENCH.glob("*.py"))
    bad = [f"{p}:{line}" for p in files for line in _listens_by_hand(ast.parse(p.read_text()))]
    assert not bad, "listening or accepting outside links/listen.py: " + ", ".join(bad)
    assert _listens_by_hand(ast.parse(LISTEN.read_text())), "the check finds links/listen.py's own"
    samples = ("s.listen(4)", "conn, addr = s.accept()", "conn = s.accept()[0]", "m, s = os.openpty()",
               "m, s = pty.openpty()", "from os import openpty", "import socketserver",
               "srv = socket.create_server(('', 0))")
    assert all(_listens_by_hand(ast.parse(code)) for code in samples)
    fine = ("link = listener.accept(0)", "Acceptor(listen)", "pid, fd = pty.fork()", "with Acceptor('pty') as l: pass")
    assert not any(_listens_by_hand(ast.parse(code)) for code in fine)
