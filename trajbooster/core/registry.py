"""The component registry that plugins fill through the ``trajbooster_register`` hook.

A plugin may register a component's implementation (and a kind's base class) as a ``"module:Class"``
reference instead of the class: the module is imported the first time :attr:`Entry.cls` is read (when the
component is built), so listing components and validating configs do not pay for heavy imports (torch,
MuJoCo). The config class is always given as a class: it is what validates the run file.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
import typing
from dataclasses import dataclass, field
from typing import Any

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import RegistryError

Ref = str | type
"""A class, or ``"package.module:Qualified.Name"`` naming one (imported on first use)."""


def _ref_name(ref: Ref) -> str:
    return ref if isinstance(ref, str) else f"{ref.__module__}:{ref.__qualname__}"


def _check_ref(ref: Ref, what: str, dist: str) -> None:
    if isinstance(ref, type):
        return
    if not (isinstance(ref, str) and ref.count(":") == 1 and all(ref.split(":"))):
        raise RegistryError(f"{dist}: {what} must be a class or 'module:Class', got {ref!r}")


def _import_ref(ref: Ref, what: str, dist: str) -> type:
    if isinstance(ref, type):
        return ref
    module_name, qualname = ref.split(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise RegistryError(f"{dist}: {what} {ref!r} cannot be imported ({type(exc).__name__}: {exc})") from exc
    if not isinstance(obj, type):
        raise RegistryError(f"{dist}: {what} {ref!r} is not a class")
    return obj


def _docstring_line(ref: Ref) -> str:
    """First docstring line of the class ``ref`` names; read from its source with :mod:`ast` while its
    module is not imported (listing components then imports nothing heavy). Written by hand: no library
    reads one class's docstring without importing its module."""
    if isinstance(ref, type):
        doc = ref.__doc__ or ""
    else:
        module_name, qualname = ref.split(":")
        module = sys.modules.get(module_name)
        if module is not None:
            obj: Any = module
            for part in qualname.split("."):
                obj = getattr(obj, part, None)
            doc = getattr(obj, "__doc__", None) or ""
        else:
            doc = _source_docstring(module_name, qualname)
    lines = doc.strip().splitlines()
    return lines[0].strip() if lines else ""


def _source_docstring(module_name: str, qualname: str) -> str:
    try:
        spec = importlib.util.find_spec(module_name)
    except (ImportError, ValueError):
        return ""
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return ""
    try:
        with open(spec.origin, encoding="utf-8") as f:
            node: Any = ast.parse(f.read(), spec.origin)
    except (OSError, SyntaxError):
        return ""
    for part in qualname.split("."):
        node = next((n for n in node.body if isinstance(n, ast.ClassDef) and n.name == part), None)
        if node is None:
            return ""
    return ast.get_docstring(node) or ""


@dataclass(frozen=True)
class Kind:
    """A component kind: its base class (or a ``"module:Class"`` reference to it) and who declared it."""

    name: str
    base_ref: Ref
    distribution: str
    description: str = ""
    _cache: dict[str, type] = field(default_factory=dict, compare=False, repr=False)

    @property
    def base(self) -> type:
        """The base class (imported on first use when declared by reference)."""
        if "base" not in self._cache:
            self._cache["base"] = _import_ref(self.base_ref, f"base class of kind {self.name!r}", self.distribution)
        return self._cache["base"]


@dataclass(frozen=True)
class Entry:
    """One registered component.

    Attributes:
        kind: Component kind (``"source"``, ``"retarget"``, or a plugin-defined kind such as ``"g1.worker"``).
        name: Name used as ``type:`` in configs.
        target: The implementation class, or a ``"module:Class"`` reference imported by :attr:`cls`.
        config_cls: Its pydantic config class.
        distribution: The installed distribution that registered it.
        version: That distribution's version.
        checks_ref: A light class (or reference) holding the implementation's class-level checks
            (``check_config``, ``camera_names``, ``check_layouts``) that the implementation subclasses, so
            ``trajbooster validate`` need not import the implementation; None: the implementation itself.
    """

    kind: str
    name: str
    target: Ref
    config_cls: type[ComponentConfig]
    distribution: str
    version: str
    checks_ref: Ref | None = None
    kind_info: Kind | None = field(default=None, compare=False, repr=False)
    _cache: dict[str, type] = field(default_factory=dict, compare=False, repr=False)

    @property
    def cls(self) -> type:
        """The implementation class, imported and checked against the kind's base on first use.

        Raises:
            RegistryError: the module cannot be imported, or the class does not implement the kind (or its
                checks class), naming the distribution.
        """
        if "cls" not in self._cache:
            what = f"{self.kind} {self.name!r}"
            cls = _import_ref(self.target, what, self.distribution)
            if self.kind_info is not None:
                _check_impl(cls, self.kind_info, self.kind, self.name, self.distribution)
            if self.checks_ref is not None and not issubclass(cls, self.checks):
                raise RegistryError(f"{self.distribution}: {cls.__qualname__} registered as {what} does not "
                                    f"subclass its checks class {self.checks.__qualname__}")
            self._cache["cls"] = cls
        return self._cache["cls"]

    @property
    def checks(self) -> type:
        """The class whose class-level checks validate a config without building (see ``checks_ref``)."""
        if self.checks_ref is None:
            return self.cls
        if "checks" not in self._cache:
            checks = _import_ref(self.checks_ref, f"checks class of {self.kind} {self.name!r}", self.distribution)
            if self.kind_info is not None and not issubclass(checks, self.kind_info.base):
                raise RegistryError(f"{self.distribution}: checks class {checks.__qualname__} of {self.kind} "
                                    f"{self.name!r} does not subclass {self.kind_info.base.__qualname__}")
            self._cache["checks"] = checks
        return self._cache["checks"]

    @property
    def loaded(self) -> bool:
        """Whether the implementation module has been imported."""
        return "cls" in self._cache

    @property
    def class_path(self) -> str:
        """``module.Class`` of the implementation, without importing it."""
        return _ref_name(self.target).replace(":", ".")

    @property
    def summary(self) -> str:
        """First line of the implementation class's docstring (read without importing it)."""
        return _docstring_line(self.target)


def _check_impl(cls: type, kind: Kind, kind_name: str, name: str, dist: str) -> None:
    if not (isinstance(cls, type) and issubclass(cls, kind.base)):
        raise RegistryError(
            f"{dist}: {cls!r} registered as {kind_name} {name!r} does not implement {kind.base.__qualname__}")
    abstract = sorted(getattr(cls, "__abstractmethods__", ()))
    if abstract:
        raise RegistryError(
            f"{dist}: {cls.__qualname__} registered as {kind_name} {name!r} leaves abstract: {', '.join(abstract)}")


class Registry:
    """Kinds and the components registered for each.

    Plugins receive a view bound to their distribution, so every entry records where it came from.
    """

    def __init__(self) -> None:
        self._kinds: dict[str, Kind] = {}
        self._entries: dict[tuple[str, str], Entry] = {}
        # components added to a kind nobody has declared yet, in registration order, each with the
        # distribution that added it: plugins register in no fixed order, so a plugin may add to a kind
        # another plugin declares later; these are checked when the kind arrives (or by finish())
        self._pending: list[tuple[str, str, Ref, type, Ref | None, tuple[str, str]]] = []
        self._dist = ("trajbooster", "")

    def _bound(self, distribution: str, version: str) -> Registry:
        view = object.__new__(Registry)
        view._kinds, view._entries, view._pending = self._kinds, self._entries, self._pending
        view._dist = (distribution, version)
        return view

    # kinds -----------------------------------------------------------------------------------
    def add_kind(self, name: str, base: Ref, description: str = "") -> None:
        """Declare a component kind (plugins use this for their sub-components, e.g. workers).

        Args:
            name: Kind name used by ``registry.add`` and :func:`~trajbooster.core.config.component`.
            base: The base class every component of the kind implements, or ``"module:Class"`` to import
                it only when a component of the kind is checked or built.
            description: One line shown by ``trajbooster plugins``.
        """
        _check_ref(base, f"base class of kind {name!r}", self._dist[0])
        if name in self._kinds:
            prev = self._kinds[name]
            if _ref_name(prev.base_ref) == _ref_name(base):
                return
            raise RegistryError(
                f"{self._dist[0]}: kind {name!r} already declared by {prev.distribution} with base "
                f"{_ref_name(prev.base_ref)}")
        self._kinds[name] = Kind(name, base, self._dist[0], description)
        waiting = [p for p in self._pending if p[0] == name]
        self._pending[:] = [p for p in self._pending if p[0] != name]
        for kind, comp, cls, config_cls, checks, dist in waiting:
            self._bound(*dist)._add_now(kind, comp, cls, config_cls, checks)

    def finish(self) -> None:
        """End of registration: components still waiting for their kind are an error.

        Raises:
            RegistryError: naming each component, the kind it was added to and the distribution that added it.
        """
        if self._pending:
            lines = [f"{p[-1][0]}: {p[0]} {p[1]!r} was added to kind {p[0]!r}, which no installed plugin declares"
                     for p in self._pending]
            raise RegistryError("; ".join(lines) + f" (declared kinds: {sorted(self._kinds)})")

    def pending(self) -> list[tuple[str, str]]:
        """``(kind, name)`` of components waiting for their kind to be declared."""
        return [(p[0], p[1]) for p in self._pending]

    def kinds(self) -> list[Kind]:
        """All declared kinds."""
        return list(self._kinds.values())

    def kind(self, name: str) -> Kind:
        """The kind called ``name``; the error lists the known kinds."""
        try:
            return self._kinds[name]
        except KeyError:
            raise RegistryError(f"unknown component kind {name!r}; known kinds: {sorted(self._kinds)}") from None

    # components --------------------------------------------------------------------------------
    def add(self, kind: str, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Register the implementation ``cls`` under ``(kind, name)``.

        ``cls`` may be ``"module:Class"``: the module is imported when the component is first built (or its
        class read), and only then checked against the kind's base. ``checks`` names a light class the
        implementation subclasses that carries its class-level checks, so ``trajbooster validate`` need
        not import a heavy implementation; without it the implementation's own are used.

        A kind not declared yet (another plugin declares it and registers later) is not an error: the
        component waits and is checked and added when the kind is declared; :meth:`finish` (called by the
        plugin loader after every plugin registered) reports components whose kind never came. The returned
        entry of a waiting component is not in :meth:`entries` until then.

        Raises:
            RegistryError: a name already taken, a class given directly not implementing the kind's base
                class (or still abstract), or a config class whose ``type`` is not ``name``.
        """
        dist = self._dist[0]
        _check_ref(cls, f"implementation of {kind} {name!r}", dist)
        if checks is not None:
            _check_ref(checks, f"checks class of {kind} {name!r}", dist)
        if kind not in self._kinds:
            if any(p[0] == kind and p[1] == name for p in self._pending):
                raise RegistryError(f"{dist}: {kind} {name!r} is already waiting for its kind")
            self._pending.append((kind, name, cls, config_cls, checks, self._dist))
            return Entry(kind, name, cls, config_cls, *self._dist, checks_ref=checks)
        return self._add_now(kind, name, cls, config_cls, checks)

    def _add_now(self, kind: str, name: str, cls: Ref, config_cls: type[ComponentConfig],
                 checks: Ref | None = None) -> Entry:
        dist, version = self._dist
        k = self.kind(kind)
        if isinstance(cls, type):  # given directly: checked now; a reference is checked when imported
            _check_impl(cls, k, kind, name, dist)
        if not (isinstance(config_cls, type) and issubclass(config_cls, ComponentConfig)):
            raise RegistryError(f"{dist}: config class for {kind} {name!r} must subclass ComponentConfig")
        field_info = config_cls.model_fields.get("type")
        allowed = typing.get_args(field_info.annotation) if field_info is not None else ()
        if allowed != (name,):
            raise RegistryError(
                f"{dist}: {config_cls.__qualname__}.type must be Literal[{name!r}] (got {allowed or None})")
        key = (kind, name)
        if key in self._entries:
            prev = self._entries[key]
            raise RegistryError(
                f"{dist}: {kind} {name!r} is already registered by {prev.distribution} ({prev.class_path})")
        entry = Entry(kind, name, cls, config_cls, dist, version, checks_ref=checks, kind_info=k)
        self._entries[key] = entry
        return entry

    def add_source(self, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Shortcut for ``add("source", ...)``."""
        return self.add("source", name, cls, config_cls, checks=checks)

    def add_workspace_mapper(self, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Shortcut for ``add("workspace_mapper", ...)``."""
        return self.add("workspace_mapper", name, cls, config_cls, checks=checks)

    def add_ee_mapper(self, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Shortcut for ``add("ee_mapper", ...)``."""
        return self.add("ee_mapper", name, cls, config_cls, checks=checks)

    def add_retarget(self, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Shortcut for ``add("retarget", ...)``."""
        return self.add("retarget", name, cls, config_cls, checks=checks)

    def add_policy(self, name: str, cls: Ref, config_cls: type[ComponentConfig], *,
            checks: Ref | None = None) -> Entry:
        """Shortcut for ``add("policy", ...)``."""
        return self.add("policy", name, cls, config_cls, checks=checks)

    def get(self, kind: str, name: str) -> Entry:
        """The entry for ``(kind, name)``; the error lists the names known for that kind."""
        self.kind(kind)
        try:
            return self._entries[(kind, name)]
        except KeyError:
            known = self.names(kind)
            raise RegistryError(
                f"unknown {kind} type {name!r}; known: {', '.join(known) if known else '(none installed)'}"
            ) from None

    def names(self, kind: str) -> list[str]:
        """Registered names for ``kind``, sorted."""
        return sorted(n for (k, n) in self._entries if k == kind)

    def entries(self) -> list[Entry]:
        """All entries, sorted by kind then name."""
        return [self._entries[k] for k in sorted(self._entries)]

    def parse_config(self, kind: str, data: Any) -> ComponentConfig:
        """Validate a ``{"type": ..., ...}`` mapping into the registered config class."""
        if isinstance(data, ComponentConfig):
            return data
        if not isinstance(data, dict):
            raise ValueError(f"a {kind} config must be a mapping with a 'type' key, got {type(data).__name__}")
        try:
            if "type" not in data:
                known = self.names(kind)
                raise ValueError(f"missing 'type'; known {kind} types: {', '.join(known) or '(none installed)'}")
            entry = self.get(kind, data["type"])
        except RegistryError as exc:
            raise ValueError(str(exc)) from None
        return entry.config_cls.model_validate(data, context={"registry": self})

    def create(self, kind: str, config: ComponentConfig | dict[str, Any]) -> Any:
        """Build the component described by ``config``."""
        cfg = self.parse_config(kind, config)
        return self.get(kind, cfg.type).cls(cfg)
