"""The configuration reference: every setting of the run file and of each installed component, as Markdown.

``trajbooster config-reference`` prints it (``docs/configuration.md`` is its output for the first-party
plugins; a test regenerates it and fails when the committed file is stale). A field's text is its
``Field(description=...)`` or, failing that, its entry in the ``Attributes:`` section of its class docstring
(Google style; both conventions are used in the project). The output is deterministic: kinds, names and
fields in a fixed order, defaults written from values, never object addresses or this machine's paths.
"""

from __future__ import annotations

import enum
import inspect
import re
import textwrap
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from trajbooster.core.config import ComponentConfig, ComponentKind, RunConfig

if TYPE_CHECKING:
    from trajbooster.core.registry import Registry

MAX_DOC_LINES = 6
"""Longest field documentation, in lines of :data:`DOC_WIDTH` characters: what a setting does, its unit and
why its default. Measurements and the history of a default belong in ``docs/experiments/``."""
DOC_WIDTH = 100
SECTION, COMPUTED, COMPONENT = "(section below)", "(computed)", "(component)"
"""Default placeholders: a nested section, a default computed from other fields, a component without a type."""


@dataclass(frozen=True)
class FieldDoc:
    """One documented setting: dotted ``path`` below its section, and the texts of the table's columns."""

    path: str
    type: str
    default: str
    constraint: str
    text: str
    owner: str
    """Qualified name of the model class that declares the field."""


def attribute_docs(cls: type) -> dict[str, str]:
    """Entries of the ``Attributes:`` sections of ``cls``'s docstring and its bases' (nearest first wins).

    Written by hand: the docstring parsers that read Google style (Sphinx's napoleon, docstring_parser,
    griffe) are documentation-build tools this project does not otherwise depend on, and the format here is
    one section of ``name: text`` entries with indented continuation lines.
    """
    found: dict[str, str] = {}
    for klass in cls.__mro__:
        if klass.__doc__ is None or klass is object:
            continue
        for name, text in _parse_attributes(inspect.cleandoc(klass.__doc__)).items():
            found.setdefault(name, text)
    return found


_ENTRY = re.compile(r"^(\w+)(?:\s*\([^)]*\))?:\s*(.*)$")


def _parse_attributes(doc: str) -> dict[str, str]:
    entries: dict[str, list[str]] = {}
    in_section, current, indent = False, None, 0
    for line in doc.splitlines():
        stripped = line.strip()
        if not in_section:
            in_section = stripped == "Attributes:" and not line.startswith(" ")
            continue
        if stripped and not line.startswith(" "):  # the next section or paragraph
            in_section, current = stripped == "Attributes:", None
            continue
        depth = len(line) - len(line.lstrip())
        match = _ENTRY.match(stripped)
        if stripped and match and (current is None or depth <= indent):
            current, indent = match.group(1), depth
            entries[current] = [match.group(2)]
        elif current is not None:
            entries[current].append(stripped)  # a blank line keeps the paragraph break
    return {name: "\n".join(lines).strip() for name, lines in entries.items()}


def doc_lines(text: str) -> int:
    """How many lines ``text`` takes wrapped at :data:`DOC_WIDTH` characters, paragraphs kept apart."""
    paragraphs = [p for p in re.split(r"\n\s*\n", text) if p.strip()]
    return sum(len(textwrap.wrap(" ".join(p.split()), DOC_WIDTH)) for p in paragraphs) + max(0, len(paragraphs) - 1)


def field_text(model: type[BaseModel], name: str) -> str:
    """The documentation of field ``name`` of ``model``: its description, else its ``Attributes:`` entry."""
    info = model.model_fields[name]
    if info.description:
        return info.description.strip()
    return attribute_docs(model).get(name, "")


# ---------------------------------------------------------------------------------------------- formatting

def _component_kind(info: Any) -> str | None:
    metadata = list(info.metadata)
    for arg in typing.get_args(info.annotation):
        metadata += getattr(arg, "__metadata__", ())
    return next((m.kind for m in metadata if isinstance(m, ComponentKind)), None)


def type_name(annotation: Any) -> str:
    """A short, stable spelling of a type annotation (``tuple[float, float] | None``, ``Literal[...]``)."""
    if annotation is type(None):
        return "None"
    if annotation is typing.Any:
        return "Any"
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        kind = next((m.kind for m in args[1:] if isinstance(m, ComponentKind)), None)
        return f"{kind} component" if kind else type_name(args[0])
    if origin in (typing.Union, types.UnionType):
        return " | ".join(type_name(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin is not None:
        base = getattr(origin, "__name__", str(origin))
        inner = ", ".join("..." if a is Ellipsis else type_name(a) for a in args)
        return f"{base}[{inner}]" if args else base
    if isinstance(annotation, type):
        return annotation.__name__
    if isinstance(annotation, typing.TypeVar | typing.ForwardRef):
        return str(annotation).replace("ForwardRef(", "").rstrip(")")
    return str(annotation).replace("typing.", "")


def _plain(value: Any) -> Any:
    if isinstance(value, BaseModel):
        return _plain(value.model_dump(mode="python"))
    if isinstance(value, dict):
        return {_plain(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_plain(v) for v in value)
    if isinstance(value, PurePath):
        if value.is_absolute():  # a default from this machine's install would make the file depend on it
            return f"<{value.name}>"
        return value.as_posix()
    if isinstance(value, enum.Enum):
        return value.value
    return value


def default_text(info: Any) -> str:
    """The default as YAML-ish text, or ``required``."""
    if info.default_factory is not None:
        try:
            value = info.default_factory()
        except TypeError:  # a factory taking the validated data
            return COMPUTED
    elif info.default is PydanticUndefined:
        return "required"
    else:
        value = info.default
    if _component_kind(info) is not None and isinstance(value, dict | BaseModel):
        kind_type = value.get("type") if isinstance(value, dict) else getattr(value, "type", None)
        return f"type: {kind_type}" if kind_type else COMPONENT
    if isinstance(value, BaseModel):
        return SECTION
    value = _plain(value)
    if value is None:
        return "None"
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(value) if not isinstance(value, str) else value
    text = re.sub(r" at 0x[0-9a-f]+", "", text)
    return text if text != "" else "''"


_BOUNDS = (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"), ("min_length", "length >="),
           ("max_length", "length <="))


def constraint_text(info: Any) -> str:
    """Bounds pydantic enforces on the field (``>= 0``, ``< 0.5``)."""
    out = []
    for meta in info.metadata:  # annotated_types' Ge, Gt, ... each carry one of these attributes
        for attr, sign in _BOUNDS:
            if getattr(meta, attr, None) is not None:
                out.append(f"{sign} {getattr(meta, attr)}")
    return ", ".join(out)


_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`(~?)([^`<]*?)(?:\s*<[^>]*>)?`")


def markdown(text: str) -> str:
    """reST inline markup of a docstring as Markdown on one table line (roles become code spans)."""
    def role(m: re.Match[str]) -> str:
        target = m.group(2).strip()
        return f"`{target.rsplit('.', 1)[-1] if m.group(1) else target}`"

    text = _ROLE.sub(role, text)
    text = re.sub(r"``(.+?)``", r"`\1`", text, flags=re.S)
    parts = text.split("`")  # outside code spans (even parts) < would read as HTML
    text = "`".join(p if i % 2 else p.replace("<", "&lt;") for i, p in enumerate(parts))
    text = re.sub(r"\s*\n\s*\n\s*", "<br>", text)
    return " ".join(text.split()).replace("|", "\\|")


# ------------------------------------------------------------------------------------------------ walking

def _nested_models(annotation: Any) -> list[type[BaseModel]]:
    """Model classes a field's value may be (a section, an optional section, a union of variants)."""
    candidates = [annotation, *typing.get_args(annotation)]
    seen: list[type[BaseModel]] = []
    for ann in candidates:
        if typing.get_origin(ann) is typing.Annotated:
            ann = typing.get_args(ann)[0]
        if isinstance(ann, type) and issubclass(ann, BaseModel) and ann not in seen:
            seen.append(ann)
    return seen


def _optional(annotation: Any) -> bool:
    return type(None) in typing.get_args(annotation)


def model_fields(model: type[BaseModel], prefix: str = "") -> Iterator[FieldDoc]:
    """Every field of ``model`` in declaration order, nested sections after their field as ``a.b``;
    component fields are not entered (each component has its own section)."""
    for name, info in model.model_fields.items():
        path = f"{prefix}{name}"
        kind = _component_kind(info)
        kind_type = f"{kind} component" + (" | None" if _optional(info.annotation) else "") if kind else None
        text = field_text(model, name)
        if not text and name == "type" and issubclass(model, ComponentConfig):
            text = f"`{info.default}` selects this component"
        yield FieldDoc(path=path, type=kind_type or type_name(info.annotation), default=default_text(info),
                       constraint=constraint_text(info), text=text, owner=model.__qualname__)
        if kind is not None:
            continue
        variants = _nested_models(info.annotation)
        for sub in variants:
            label = path
            if len(variants) > 1:
                tag = next((f for f in ("kind", "type") if f in sub.model_fields), None)
                label = f"{path}[{tag}={sub.model_fields[tag].default}]" if tag else f"{path}[{sub.__name__}]"
            yield from model_fields(sub, label + ".")


def all_fields(registry: Registry) -> Iterator[tuple[str, FieldDoc]]:
    """``(section title, field)`` for the run file and every registered component."""
    for doc in model_fields(RunConfig):
        yield "run file", doc
    for entry in registry.entries():
        for doc in model_fields(entry.config_cls):
            yield f"{entry.kind} {entry.name}", doc


# ---------------------------------------------------------------------------------------------- rendering

HEADER = """\
# Configuration reference

Generated by `trajbooster config-reference --output docs/configuration.md` from the pydantic models of the
run file and of every installed component (`--check docs/configuration.md` exits with status 1 when this file
is stale, and so does `tests/test_config_reference.py`). A run file (`configs/*.yaml`) picks each component by
`type:`; nested sections are written `a.b` below. Bounds are what validation enforces. Units are SI unless a
description says otherwise; a `--set key=value` on the command line overrides any of these.
"""


def _table(rows: list[FieldDoc]) -> list[str]:
    out = ["| setting | type | default | bounds | description |", "|---|---|---|---|---|"]
    for r in rows:
        default = r.default if r.default in (SECTION, COMPUTED, COMPONENT) else f"`{r.default}`".replace("|", "\\|")
        out.append(f"| `{r.path}` | {markdown(r.type)} | {default} | {r.constraint} | {markdown(r.text)} |")
    return out


def _summary(cls: type) -> str:
    doc = inspect.cleandoc(cls.__doc__ or "")
    first = doc.split("\n\n", 1)[0]
    return markdown(first)


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but ``-`` / ``_`` dropped, spaces -> ``-``."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def render(registry: Registry) -> str:
    """The whole reference as Markdown."""
    entries = registry.entries()
    contents = ["- [Run file](#run-file): `name`, `output_dir`, `seed`, `export`, `training`, `execution`, and the "
                "component of each kind"]
    for kind in sorted({e.kind for e in entries}):
        names = [f"[`{e.name}`](#{_anchor(f'`{kind}` `{e.name}`')})" for e in entries if e.kind == kind]
        contents.append(f"- `{kind}`: " + ", ".join(names))
    lines = [HEADER, *contents, "", "## Run file", "", _summary(RunConfig), "",
             *_table(list(model_fields(RunConfig))), ""]
    for kind in sorted({e.kind for e in entries}):
        info = registry.kind(kind)
        lines += [f"## Kind `{kind}`", ""]
        if info.description:
            lines += [markdown(info.description), ""]
        for entry in (e for e in entries if e.kind == kind):
            cls = entry.config_cls
            lines += [f"### `{kind}` `{entry.name}`", "",
                      f"Distribution `{entry.distribution}`, config class `{cls.__module__}.{cls.__qualname__}`.",
                      ""]
            summary = _summary(cls)
            if summary:
                lines += [summary, ""]
            lines += [*_table(list(model_fields(cls))), ""]
    return "\n".join(lines).rstrip() + "\n"


def stale_message(path: Path, expected: str) -> str | None:
    """None when the file at ``path`` holds ``expected``; else what differs first and how to regenerate."""
    current = path.read_text() if path.exists() else ""
    if current == expected:
        return None
    old, new = current.splitlines(), expected.splitlines()
    line = next((i for i, (a, b) in enumerate(zip(old, new, strict=False)) if a != b), min(len(old), len(new)))
    return (f"{path} is stale (first difference at line {line + 1}); regenerate it with "
            f"`trajbooster config-reference --output {path}`")
