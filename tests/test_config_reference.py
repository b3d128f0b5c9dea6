"""The configuration reference (``docs/configuration.md``) is current, and every setting is documented briefly.

Every config field of the run file and of each installed component is rendered by
``trajbooster config-reference``; regenerating it must give the committed file. Each field's documentation
(its ``description`` or its ``Attributes:`` docstring entry) stays within ``MAX_DOC_LINES`` lines: what it
does, its unit and why its default. Measurements belong in ``docs/experiments/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from click.testing import CliRunner
from pydantic import Field

from trajbooster.core import cli as cli_mod
from trajbooster.core.config import ComponentConfig
from trajbooster.core.config_reference import MAX_DOC_LINES, all_fields, attribute_docs, doc_lines, render
from trajbooster.core.plugins import get_registry, load_plugins

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "docs" / "configuration.md"


def test_committed_reference_is_current():
    # a fresh registry, as `trajbooster config-reference` builds in a new process: other tests add test-only
    # components (e.g. a stand-still G1 worker) to the process-wide one
    expected = render(load_plugins().registry)
    assert REFERENCE.read_text() == expected, (
        "docs/configuration.md is stale: run `trajbooster config-reference --output docs/configuration.md`")


def test_reference_is_deterministic_and_machine_free():
    text = render(get_registry())
    assert text == render(get_registry())
    assert " at 0x" not in text
    assert str(REPO) not in text and "site-packages" not in text


def test_check_mode_fails_on_a_stale_file(tmp_path):
    current = render(get_registry())
    good = tmp_path / "good.md"
    good.write_text(current)
    ok = CliRunner().invoke(cli_mod.cli, ["config-reference", "--check", str(good)])
    assert ok.exit_code == 0, ok.output
    stale = tmp_path / "stale.md"
    stale.write_text(current.replace("episodes per atomically written shard", "episodes per shard"))
    res = CliRunner().invoke(cli_mod.cli, ["config-reference", "--check", str(stale)])
    assert res.exit_code == 1
    assert "stale" in res.output and "config-reference --output" in res.output
    out = tmp_path / "written.md"
    CliRunner().invoke(cli_mod.cli, ["config-reference", "--output", str(out)])
    assert out.read_text() == current


def test_rows_carry_type_default_bounds_and_text():
    """Spot checks against the models' source: a core field with a description, a component field, a
    nested section, a plugin field documented in its class's ``Attributes:`` section."""
    text = render(get_registry())
    assert ("| `export.shard_size` | int | `8` | >= 1 | episodes per atomically written shard |") in text
    assert "| `retarget` | retarget component | `required` |" in text
    assert "| `training.closed_loop.episodes_per_cell` | int | `0` | >= 0 |" in text
    assert "| `min_height` | float | `0.3` | > 0.2, < 0.78 | Lowest pelvis height command accepted (m). |" in text
    assert "### `g1.worker` `model_based`" in text and "### `source` `agibot`" in text


def test_every_component_and_section_is_in_the_reference():
    registry = get_registry()
    text = render(registry)
    for entry in registry.entries():
        assert f"### `{entry.kind}` `{entry.name}`" in text
    sections = {title for title, _ in all_fields(registry)}
    assert "run file" in sections and len(sections) == len(registry.entries()) + 1


class _Documented(ComponentConfig):
    """A config documented both ways.

    Attributes:
        gain: Feedback gain (1/s),
            continued on a second line.

            A second paragraph.
        limit (float): Largest value (m).
        both: Docstring text, overridden by the description.
    """

    type: Literal["documented"] = "documented"
    gain: float = 1.0
    limit: float = 2.0
    both: int = Field(0, description="from the description")


def test_attribute_entries_are_parsed():
    docs = attribute_docs(_Documented)
    assert docs["gain"] == "Feedback gain (1/s),\ncontinued on a second line.\n\nA second paragraph."
    assert docs["limit"] == "Largest value (m)."
    from trajbooster.core.config_reference import field_text

    assert field_text(_Documented, "both") == "from the description"
    assert field_text(_Documented, "gain").startswith("Feedback gain")


def test_doc_lines_counts_wrapped_lines_and_paragraph_breaks():
    # 50 words of 4 letters: 249 characters, 20 words (99 characters) to a 100-column line -> 3 lines
    one = " ".join(["abcd"] * 50)
    assert doc_lines(one) == 3
    assert doc_lines(one + "\n\n" + "short") == 3 + 1 + 1
    assert doc_lines("") == 0



def test_no_field_documentation_is_longer_than_the_limit():
    long = [(title, f.path, doc_lines(f.text)) for title, f in all_fields(get_registry())
            if doc_lines(f.text) > MAX_DOC_LINES]
    assert not long, f"field docs longer than {MAX_DOC_LINES} lines (move measurements to docs/experiments/): {long}"


PACKAGES = ("trajbooster", "trajbooster_agibot", "trajbooster_g1", "trajbooster_gr00t", "trajbooster_lerobot",
            "trajbooster_urdf_arms")


def test_no_model_field_in_the_packages_is_documented_at_length():
    """The same limit for every pydantic model of the first-party packages, registered or not (training
    configs of the learned manager, layouts, simulation options)."""
    import importlib
    import inspect
    import pkgutil

    from pydantic import BaseModel

    from trajbooster.core.config_reference import model_fields

    models: set[type] = set()
    for name in PACKAGES:
        package = importlib.import_module(name)
        for info in pkgutil.walk_packages(package.__path__, name + "."):
            if ".tests" in info.name:
                continue
            module = importlib.import_module(info.name)
            models |= {c for c in vars(module).values()
                       if inspect.isclass(c) and issubclass(c, BaseModel) and c.__module__ == module.__name__}
    assert len(models) > 30  # the walk found the packages' models
    long = sorted((m.__module__, m.__qualname__, f.path, doc_lines(f.text)) for m in models
                  for f in model_fields(m) if doc_lines(f.text) > MAX_DOC_LINES)
    assert not long, f"field docs longer than {MAX_DOC_LINES} lines: {long}"


def test_every_setting_says_what_it_does():
    undocumented = sorted({(title, f.path) for title, f in all_fields(get_registry()) if not f.text.strip()})
    assert not undocumented, f"settings without a description: {undocumented}"
