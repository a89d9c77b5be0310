"""The one registry style: errors, availability, facts, entry points and plugin modules."""

from __future__ import annotations

import sys
import textwrap

import pytest

from olistvrp.core.registry import Registry, RegistryError, Unavailable, UnknownName, load_plugin
from olistvrp.solvers.facts import SolverFacts


def _module(tmp_path, name: str, body: str):
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(body))
    return tmp_path / f"{name}.py"


@pytest.fixture
def on_path(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    for name in [m for m in sys.modules if m.startswith("olistvrp_test_")]:
        del sys.modules[name]


def test_unknown_names_are_one_error_for_every_kind():
    solvers = Registry("solver", {"b": "math:floor", "a": "math:ceil"}, default_facts=SolverFacts())
    inits = Registry("initializer", {"x": "math:floor"})
    for registry, listed in ((solvers, "b, a"), (inits, "x")):
        with pytest.raises(UnknownName, match=f"^unknown {registry.kind} 'nope'; registered: {listed}$") as caught:
            registry.load("nope")
        # Both meanings kept: a missing key, and bad input the command line reports in one line.
        assert isinstance(caught.value, KeyError) and isinstance(caught.value, ValueError)
    assert solvers.load("a") is __import__("math").ceil


def test_unavailable_entries_say_why_and_the_others_still_work(on_path):
    _module(
        on_path,
        "olistvrp_test_broken",
        "def unavailable_reason():\n    return 'needs a licence file'\ndef run(*a):\n    pass\n",
    )
    registry = Registry(
        "solver",
        {
            "ok": "math:floor",
            "missing": "olistvrp_test_nowhere:run",
            "broken": "olistvrp_test_broken:run",
            "typo": "math:flor",
        },
    )
    status = registry.status()
    assert status["ok"] is None
    assert "ModuleNotFoundError" in status["missing"] and "olistvrp_test_nowhere" in status["missing"]
    assert status["broken"] == "solver 'broken' (olistvrp_test_broken:run) is unavailable: needs a licence file"
    assert "AttributeError" in status["typo"]
    assert registry.available() == ("ok",)
    assert set(registry.unavailable()) == {"missing", "broken", "typo"}
    with pytest.raises(Unavailable, match="needs a licence file"):
        registry.load("broken")
    assert registry.resolve("all") == (("ok",), registry.unavailable())
    assert registry.resolve(["none", "ok"], also=("none",)) == (("none", "ok"), {})
    with pytest.raises(UnknownName):
        registry.resolve(["ok", "ghost"])


def test_registering_twice_needs_replace_and_keeps_facts(tmp_path):
    registry = Registry("solver", default_facts=SolverFacts())
    registry.register("s", "math:floor", SolverFacts(answers_budgets=True))
    registry.register("s", "math:floor")  # a re-imported plugin: same target, nothing changes
    assert registry.facts("s") == SolverFacts(answers_budgets=True)
    with pytest.raises(RegistryError, match="'s' is already registered .*replace=True"):
        registry.register("s", "math:ceil")
    registry.register("s", "math:ceil", replace=True)
    assert registry.load("s") is __import__("math").ceil and registry.facts("s") == SolverFacts()
    for bad in ("", "a,b", " s", "all", "none"):
        with pytest.raises(RegistryError):
            registry.register(bad, "math:floor")
    with pytest.raises(RegistryError, match="module:callable"):
        registry.register("t", "nocolon")
    with pytest.raises(RegistryError, match="module:callable"):
        registry.register("t", 42)


def test_callables_register_directly_and_read_as_their_import_path():
    registry = Registry("initializer")

    def mine(instance, n, seed, cap):
        return None

    registry.register("mine", mine)
    assert registry.load("mine") is mine
    assert (
        registry["mine"] == f"{__name__}:test_callables_register_directly_and_read_as_their_import_path.<locals>.mine"
    )


def test_the_mapping_view_keeps_dict_style_edits_working():
    registry = Registry("initializer", {"a": "math:floor"})
    registry["b"] = "math:ceil"
    assert list(registry) == ["a", "b"] and registry["b"] == "math:ceil" and "b" in registry and len(registry) == 2
    registry["b"] = "olistvrp_test_gone:f"  # replaces, and forgets the imported target
    assert registry.status()["b"] is not None
    del registry["b"]
    assert "b" not in registry and registry.pop("a") == "math:floor" and not registry
    with pytest.raises(KeyError):
        registry["a"]


def test_parse_names_checks_each_name():
    registry = Registry("initializer", {"a": "math:floor", "b": "math:ceil", "gone": "olistvrp_test_gone:f"})
    assert registry.parse_names(" a, b") == ("a", "b")
    with pytest.raises(RegistryError, match="named twice"):
        registry.parse_names("a,a")
    with pytest.raises(RegistryError, match="no initializer named .*; choose from a, b, gone"):
        registry.parse_names(" , ")
    with pytest.raises(Unavailable, match="gone"):
        registry.parse_names("a,gone")


def test_entry_points_of_installed_packages_are_read(on_path):
    """A real distribution on sys.path (a .dist-info folder), found by importlib.metadata."""
    _module(on_path, "olistvrp_test_ep", "def start(*a):\n    return 'ep'\n")
    info = on_path / "olistvrp_test_ep-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: olistvrp-test-ep\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[olistvrp.initializers]\nfrom_ep = olistvrp_test_ep:start\ntaken = olistvrp_test_ep:start\n"
    )
    registry = Registry("initializer", {"taken": "math:floor"}, group="olistvrp.initializers")
    with pytest.warns(UserWarning, match="'taken' .* is ignored: that initializer name is taken by math:floor"):
        names = list(registry)
    assert names == ["taken", "from_ep"]
    assert registry.load("from_ep")() == "ep" and registry.load("taken") is __import__("math").floor
    assert registry.entry("from_ep").source == "entry point of olistvrp-test-ep"


def test_plugins_load_from_a_module_name_or_a_file(on_path):
    _module(on_path, "olistvrp_test_plugin", "LOADED = True\n")
    assert load_plugin("olistvrp_test_plugin").LOADED
    (on_path / "elsewhere").mkdir()
    path = _module(on_path / "elsewhere", "olistvrp_test_file_plugin", "VALUE = 7\n")
    assert load_plugin(str(path)).VALUE == 7
    assert load_plugin(str(path)) is sys.modules["olistvrp_test_file_plugin"]  # once per process
    with pytest.raises(RegistryError, match="plugin module 'olistvrp_test_absent' not found"):
        load_plugin("olistvrp_test_absent")
    with pytest.raises(RegistryError, match="not found"):
        load_plugin(str(on_path / "absent.py"))
    _module(on_path, "olistvrp_test_bad_plugin", "import olistvrp_test_dependency_missing\n")
    with pytest.raises(RegistryError, match="failed to import: ModuleNotFoundError"):
        load_plugin("olistvrp_test_bad_plugin")


def test_a_module_that_registers_its_own_entry_point_target_is_no_conflict(on_path):
    registry = Registry("initializer")
    _module(on_path, "olistvrp_test_self", "def start(*a):\n    return 'self'\n")
    registry.register("self", "olistvrp_test_self:start", source="entry point of a package")
    module = load_plugin("olistvrp_test_self")
    registry.register("self", module.start)  # what the module's own register call does
    assert registry.load("self") is module.start


def test_solver_facts_say_how_starts_are_used():
    from olistvrp.core.registry import RegistryError
    from olistvrp.solvers import solver_facts
    from olistvrp.solvers.facts import SolverFacts

    assert solver_facts("hgs").start_use == "population"
    assert solver_facts("pyvrp").start_use == solver_facts("ortools").start_use == "best"
    with pytest.raises(RegistryError, match="start_use must be one of best, population"):
        SolverFacts(start_use="all")


def test_names_or_all_is_the_one_reading_of_a_name_list():
    from olistvrp.core.registry import names_or_all

    assert names_or_all("all") == "all" and names_or_all(" all ") == "all" and names_or_all(["all"]) == "all"
    assert names_or_all(" a, b,c ") == ("a", "b", "c") == names_or_all(["a", "b", "c"])
    for bad, message in ((" , ", "no solver named"), ("a,a", "named twice: a"), ("a,all", "stands alone"), ([], "no")):
        with pytest.raises(ValueError, match=message):
            names_or_all(bad, "solver")
