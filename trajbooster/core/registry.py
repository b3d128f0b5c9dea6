"""The component registry that plugins fill through the ``trajbooster_register`` hook."""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Any

from trajbooster.core.config import ComponentConfig
from trajbooster.core.errors import RegistryError


@dataclass(frozen=True)
class Entry:
    """One registered component.

    Attributes:
        kind: Component kind (``"source"``, ``"retarget"``, or a plugin-defined kind such as ``"g1.worker"``).
        name: Name used as ``type:`` in configs.
        cls: The implementation class.
        config_cls: Its pydantic config class.
        distribution: The installed distribution that registered it.
        version: That distribution's version.
    """

    kind: str
    name: str
    cls: type
    config_cls: type[ComponentConfig]
    distribution: str
    version: str

    @property
    def summary(self) -> str:
        """First line of the class docstring."""
        doc = (self.cls.__doc__ or "").strip().splitlines()
        return doc[0] if doc else ""


@dataclass(frozen=True)
class Kind:
    """A component kind: its base class and who declared it."""

    name: str
    base: type
    distribution: str
    description: str = ""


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
        self._pending: list[tuple[str, str, type, type, tuple[str, str]]] = []
        self._dist = ("trajbooster", "")

    def _bound(self, distribution: str, version: str) -> Registry:
        view = object.__new__(Registry)
        view._kinds, view._entries, view._pending = self._kinds, self._entries, self._pending
        view._dist = (distribution, version)
        return view

    # kinds -----------------------------------------------------------------------------------
    def add_kind(self, name: str, base: type, description: str = "") -> None:
        """Declare a component kind (plugins use this for their sub-components, e.g. workers)."""
        if name in self._kinds:
            prev = self._kinds[name]
            if prev.base is base:
                return
            raise RegistryError(
                f"{self._dist[0]}: kind {name!r} already declared by {prev.distribution} with base "
                f"{prev.base.__qualname__}")
        self._kinds[name] = Kind(name, base, self._dist[0], description)
        waiting = [p for p in self._pending if p[0] == name]
        self._pending[:] = [p for p in self._pending if p[0] != name]
        for kind, comp, cls, config_cls, dist in waiting:
            self._bound(*dist)._add_now(kind, comp, cls, config_cls)

    def finish(self) -> None:
        """End of registration: components still waiting for their kind are an error.

        Raises:
            RegistryError: naming each component, the kind it was added to and the distribution that added it.
        """
        if self._pending:
            lines = [f"{dist[0]}: {kind} {comp!r} was added to kind {kind!r}, which no installed plugin declares"
                     for kind, comp, _, _, dist in self._pending]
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
    def add(self, kind: str, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Register ``cls`` under ``(kind, name)``.

        A kind not declared yet (another plugin declares it and registers later) is not an error: the
        component waits and is checked and added when the kind is declared; :meth:`finish` (called by the
        plugin loader after every plugin registered) reports components whose kind never came. The returned
        entry of a waiting component is not in :meth:`entries` until then.

        Raises:
            RegistryError: a name already taken, ``cls`` not implementing the kind's base class (or still
                abstract), or a config class whose ``type`` is not ``name``.
        """
        if kind not in self._kinds:
            if any(p[0] == kind and p[1] == name for p in self._pending):
                raise RegistryError(f"{self._dist[0]}: {kind} {name!r} is already waiting for its kind")
            self._pending.append((kind, name, cls, config_cls, self._dist))
            return Entry(kind, name, cls, config_cls, *self._dist)
        return self._add_now(kind, name, cls, config_cls)

    def _add_now(self, kind: str, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        dist, version = self._dist
        k = self.kind(kind)
        if not (isinstance(cls, type) and issubclass(cls, k.base)):
            raise RegistryError(
                f"{dist}: {cls!r} registered as {kind} {name!r} does not implement {k.base.__qualname__}")
        abstract = sorted(getattr(cls, "__abstractmethods__", ()))
        if abstract:
            raise RegistryError(
                f"{dist}: {cls.__qualname__} registered as {kind} {name!r} leaves abstract: {', '.join(abstract)}")
        if not (isinstance(config_cls, type) and issubclass(config_cls, ComponentConfig)):
            raise RegistryError(f"{dist}: config class for {kind} {name!r} must subclass ComponentConfig")
        field = config_cls.model_fields.get("type")
        allowed = typing.get_args(field.annotation) if field is not None else ()
        if allowed != (name,):
            raise RegistryError(
                f"{dist}: {config_cls.__qualname__}.type must be Literal[{name!r}] (got {allowed or None})")
        key = (kind, name)
        if key in self._entries:
            prev = self._entries[key]
            raise RegistryError(
                f"{dist}: {kind} {name!r} is already registered by {prev.distribution} "
                f"({prev.cls.__module__}.{prev.cls.__qualname__})")
        entry = Entry(kind, name, cls, config_cls, dist, version)
        self._entries[key] = entry
        return entry

    def add_source(self, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Shortcut for ``add("source", ...)``."""
        return self.add("source", name, cls, config_cls)

    def add_workspace_mapper(self, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Shortcut for ``add("workspace_mapper", ...)``."""
        return self.add("workspace_mapper", name, cls, config_cls)

    def add_ee_mapper(self, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Shortcut for ``add("ee_mapper", ...)``."""
        return self.add("ee_mapper", name, cls, config_cls)

    def add_retarget(self, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Shortcut for ``add("retarget", ...)``."""
        return self.add("retarget", name, cls, config_cls)

    def add_policy(self, name: str, cls: type, config_cls: type[ComponentConfig]) -> Entry:
        """Shortcut for ``add("policy", ...)``."""
        return self.add("policy", name, cls, config_cls)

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
