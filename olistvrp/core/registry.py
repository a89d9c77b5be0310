"""One registry style for solvers and initializers.

A `Registry` maps names to `"module:callable"` targets (or to callables
registered at run time), imported on first use, so a missing optional
library makes only that name unavailable, with the reason. Both kinds raise
the same errors with the same messages and report availability the same way
(`status()`: name -> None if usable here, else why not). Each entry carries
its facts (`olistvrp.solvers.facts.SolverFacts`,
`olistvrp.initializers.registry.InitializerFacts`), declared by the kind that
owns them, so what the harness needs to know about a name sits in one place.

Plugins add entries in three ways: `Registry.register` (through
`olistvrp.register_initializer` / `olistvrp.register_solver`), packages that
declare entry points in the groups `olistvrp.initializers` / `olistvrp.solvers`
(read on first use of the registry), and plugin modules named with
`olistvrp evaluate --plugin MODULE`, which `load_plugins` imports; a module
registers its entries when imported, so a worker process that imports it
sees the same names.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping, MutableMapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ALL = "all"


def names_or_all(value: str | Sequence[str], kind: str = "name") -> tuple[str, ...] | str:
    """The one reading of a list of names: ``"all"``, or the names, given as one comma-separated string or a sequence.

    Parameters
    ----------
    value
        ``"all"``, ``"a,b"`` or ``("a", "b")``; spaces around names are dropped.
    kind
        What the names are (``"solver"``), for the message.

    Returns
    -------
    tuple of str or str
        ``"all"``, or the names in the given order.

    Raises
    ------
    ValueError
        When no name is given, a name is repeated, or "all" is mixed with names.
    """
    parts = value.split(",") if isinstance(value, str) else [str(v) for v in value]
    names = tuple(p.strip() for p in parts if p.strip())
    if names == (ALL,):
        return ALL
    if not names:
        raise ValueError(f"no {kind} named (give names separated by commas, or {ALL})")
    if ALL in names:
        raise ValueError(f"{ALL!r} stands alone, not among other {kind} names: {', '.join(names)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{kind} named twice: {', '.join(repeated)}")
    return names


class RegistryError(ValueError):
    """A name that cannot be used: unknown, unavailable here, or registered twice."""

    def __str__(self) -> str:  # KeyError (a base of UnknownName) would quote the message
        return str(self.args[0]) if self.args else ""


class UnknownName(RegistryError, KeyError):
    """No entry of that name (a KeyError too, so mapping-style lookups keep their meaning)."""


class Unavailable(RegistryError):
    """A registered entry that cannot be used here (its import failed, or its module says why not)."""


@dataclass(frozen=True)
class Entry:
    """One registered name: its target (import path or object), facts and where it came from."""

    name: str
    target: str | Callable[..., Any]
    facts: Any = None
    source: str = "built-in"

    def __post_init__(self) -> None:
        if isinstance(self.target, str):
            module, sep, attr = self.target.partition(":")
            if not sep or not module or not attr:
                raise RegistryError(f"{self.name!r}: a target must be 'module:callable', got {self.target!r}")
        elif not callable(self.target):
            raise RegistryError(f"{self.name!r}: a target must be 'module:callable' or a callable, got {self.target!r}")

    @property
    def label(self) -> str:
        """The target as `module:callable` (for messages and stored results)."""
        if isinstance(self.target, str):
            return self.target
        module = getattr(self.target, "__module__", "?")
        return f"{module}:{getattr(self.target, '__qualname__', type(self.target).__name__)}"


def _import_target(target: str) -> Any:
    module_name, _, attr = target.partition(":")
    module = importlib.import_module(module_name)
    # A module may say it cannot run here (a library too old, a binary missing).
    check = getattr(module, "unavailable_reason", None)
    reason = check() if callable(check) else None
    if reason:
        raise Unavailable(reason)
    obj = module
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class Registry(MutableMapping[str, str]):
    """Names of one kind (`"solver"`, `"initializer"`) -> lazily imported callables.

    As a mapping it reads name -> target label, in registration order, and
    `registry[name] = "module:callable"` registers (or replaces) an entry.
    """

    def __init__(
        self,
        kind: str,
        entries: Mapping[str, str | Entry] | None = None,
        *,
        group: str | None = None,
        default_facts: Any = None,
    ) -> None:
        self.kind = kind
        self.group = group
        self.default_facts = default_facts
        self._entries: dict[str, Entry] = {}
        self._loaded: dict[str, tuple[Any, str | None]] = {}
        self._entry_points_read = group is None
        for name, entry in (entries or {}).items():
            self.register(
                name,
                entry.target if isinstance(entry, Entry) else entry,
                entry.facts if isinstance(entry, Entry) else None,
            )

    # -- registering -------------------------------------------------------------

    def register(
        self,
        name: str,
        target: str | Callable[..., Any],
        facts: Any = None,
        *,
        replace: bool = False,
        source: str = "built-in",
    ) -> Entry:
        """Add `name`; a name already registered to another target needs `replace=True`
        (registering the same target again, as a re-imported plugin does, changes nothing)."""
        if not isinstance(name, str) or not name.strip() or "," in name or name != name.strip():
            raise RegistryError(f"a {self.kind} name must be a non-empty word without commas, got {name!r}")
        if name in (ALL, "none"):
            raise RegistryError(f"{name!r} is reserved and cannot name a {self.kind}")
        old = self._entries.get(name)
        entry = Entry(name, target, self.default_facts if facts is None else facts, source)
        # The same target again (a plugin imported twice, or an entry point whose module registers
        # itself when imported) keeps the entry's facts; the target is compared by its import path.
        same = old is not None and old.label == entry.label
        if old is not None and same and facts is None:
            entry = Entry(name, target, old.facts, old.source)
        if old is not None and not replace and not (same and old.facts == entry.facts):
            raise RegistryError(
                f"{self.kind} {name!r} is already registered ({old.label}, {old.source}); "
                f"pass replace=True to replace it with {entry.label}"
            )
        self._entries[name] = entry
        self._loaded.pop(name, None)
        return entry

    def _read_entry_points(self) -> None:
        """Entries declared by installed packages; a name already taken is not replaced (and it is said)."""
        if self._entry_points_read or self.group is None:
            return
        self._entry_points_read = True
        for point in importlib.metadata.entry_points(group=self.group):
            dist = getattr(point.dist, "name", None) or "an installed package"
            if point.name in self._entries:
                old = self._entries[point.name]
                warnings.warn(
                    f"entry point {point.name!r} = {point.value!r} of {dist} (group {self.group}) is "
                    f"ignored: that {self.kind} name is taken by {old.label} ({old.source})",
                    stacklevel=3,
                )
                continue
            try:
                self.register(point.name, point.value, source=f"entry point of {dist}")
            except RegistryError as error:
                warnings.warn(f"entry point of {dist} (group {self.group}) is ignored: {error}", stacklevel=3)

    # -- looking up --------------------------------------------------------------

    def entry(self, name: str) -> Entry:
        """The entry of `name`; UnknownName (listing the registered names) if there is none."""
        self._read_entry_points()
        if name not in self._entries:
            raise UnknownName(f"unknown {self.kind} {name!r}; registered: {', '.join(self._entries)}")
        return self._entries[name]

    def facts(self, name: str) -> Any:
        return self.entry(name).facts

    def _try_load(self, name: str) -> tuple[Any, str | None]:
        entry = self.entry(name)
        if name not in self._loaded:
            try:
                obj = _import_target(entry.target) if isinstance(entry.target, str) else entry.target
                if not callable(obj):
                    raise TypeError(f"{entry.label} is not callable")
                self._loaded[name] = (obj, None)
            except Unavailable as error:
                self._loaded[name] = (None, str(error))
            except Exception as error:  # ImportError and friends: the reason is the message
                self._loaded[name] = (None, f"{type(error).__name__}: {error}")
        return self._loaded[name]

    def load(self, name: str) -> Callable[..., Any]:
        """The callable registered as `name`; UnknownName or Unavailable (saying why) otherwise."""
        obj, reason = self._try_load(name)
        if obj is None:
            raise Unavailable(f"{self.kind} {name!r} ({self._entries[name].label}) is unavailable: {reason}")
        return obj

    def status(self) -> dict[str, str | None]:
        """Every registered name -> None if usable here, else why not (importing each one)."""
        self._read_entry_points()
        status = {}
        for name in list(self._entries):
            obj, reason = self._try_load(name)
            status[name] = (
                None
                if obj is not None
                else f"{self.kind} {name!r} ({self._entries[name].label}) is unavailable: {reason}"
            )
        return status

    def available(self) -> tuple[str, ...]:
        """The names usable here, in registration order."""
        return tuple(name for name, reason in self.status().items() if reason is None)

    def unavailable(self) -> dict[str, str]:
        """Registered names that cannot be used here -> why."""
        return {name: reason for name, reason in self.status().items() if reason is not None}

    def resolve(
        self, requested: Sequence[str] | str, *, also: Sequence[str] = ()
    ) -> tuple[tuple[str, ...], dict[str, str]]:
        """(usable names, {unavailable name: why}) for `requested` ("all" = every registered name).

        Unknown names raise; names in `also` (such as "none") pass through as they are.
        Only the named entries are imported."""
        names = list(self) if requested == ALL else list(requested)
        usable, skipped = [], {}
        for name in names:
            if name in also:
                usable.append(name)
                continue
            try:
                self.load(name)
                usable.append(name)
            except Unavailable as error:
                skipped[name] = str(error)
        return tuple(usable), skipped

    def parse_names(self, text: str) -> tuple[str, ...]:
        """`"a,b"` -> ("a", "b"): each name registered and usable, none named twice ("all" is not a name here)."""
        try:
            names = names_or_all(text, self.kind)
        except ValueError as error:
            raise RegistryError(f"{error}; choose from {', '.join(self)}") from None
        if isinstance(names, str):  # "all"
            raise RegistryError(f"name the {self.kind}s one by one; choose from {', '.join(self)}")
        for name in names:
            self.load(name)
        return names

    # -- the mapping view: name -> target label ---------------------------------

    def __getitem__(self, name: str) -> str:
        try:
            return self.entry(name).label
        except UnknownName:
            raise KeyError(name) from None

    def __setitem__(self, name: str, target: str) -> None:
        old = self._entries.get(name)
        self.register(name, target, old.facts if old is not None else None, replace=True)

    def __delitem__(self, name: str) -> None:
        del self._entries[name]
        self._loaded.pop(name, None)

    def __iter__(self) -> Iterator[str]:
        self._read_entry_points()
        return iter(list(self._entries))

    def __len__(self) -> int:
        self._read_entry_points()
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        self._read_entry_points()
        return name in self._entries

    def clear_cache(self) -> None:
        """Forget imported targets (and unavailability reasons): the next lookup imports again."""
        self._loaded.clear()

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self)})"


# -- plugin modules -----------------------------------------------------------------


def load_plugin(spec: str) -> Any:
    """Import a plugin: a module name (`my_package.olistvrp_plugin`) or a `.py` file.

    Importing it runs its `register_initializer` / `register_solver` calls.
    A file is imported under its stem, once per process."""
    path = Path(spec)
    if spec.endswith(".py"):
        if not path.is_file():
            raise RegistryError(f"plugin file {spec} not found")
        name = path.stem
        loaded = sys.modules.get(name)
        if loaded is not None and Path(getattr(loaded, "__file__", "") or "").resolve() == path.resolve():
            return loaded
        module_spec = importlib.util.spec_from_file_location(name, path)
        if module_spec is None or module_spec.loader is None:
            raise RegistryError(f"plugin file {spec} cannot be imported")
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module
        try:
            module_spec.loader.exec_module(module)
        except Exception as error:
            sys.modules.pop(name, None)
            raise RegistryError(f"plugin file {spec} failed to import: {type(error).__name__}: {error}") from error
        return module
    try:
        return importlib.import_module(spec)
    except ModuleNotFoundError as error:
        if error.name and spec.startswith(error.name):
            raise RegistryError(f"plugin module {spec!r} not found (is it on PYTHONPATH?)") from error
        raise RegistryError(f"plugin module {spec!r} failed to import: {type(error).__name__}: {error}") from error
    except RegistryError:
        raise
    except Exception as error:
        raise RegistryError(f"plugin module {spec!r} failed to import: {type(error).__name__}: {error}") from error


def load_plugins(specs: Sequence[str]) -> tuple[str, ...]:
    """Import every plugin in `specs`, in order; returns them with files as absolute paths,
    so that worker processes import the same ones wherever they run."""
    loaded = []
    for spec in map(str, specs):
        load_plugin(spec)
        loaded.append(str(Path(spec).resolve()) if spec.endswith(".py") else spec)
    return tuple(loaded)
