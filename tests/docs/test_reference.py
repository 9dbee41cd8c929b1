"""The generated reference pages (scripts/docgen.py) list every key and every command."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from victimfusion import load_config

ROOT = Path(__file__).resolve().parents[2]


def _docgen():
    spec = importlib.util.spec_from_file_location("docgen", ROOT / "scripts" / "docgen.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("docgen", module)
    spec.loader.exec_module(module)
    return module


docgen = _docgen()


def key_html(key: str) -> str:
    """How a generated table shows a key (it may break at its dots)."""
    return "<code>" + key.replace(".", ".<wbr>") + "</code>"


@pytest.fixture(scope="module")
def rows():
    """The reference's rows by key (a key may have a row per method or detector type)."""
    by_key: dict[str, list] = {}
    for row in docgen.config_rows():
        by_key.setdefault(row.key, []).append(row)
    return by_key


@pytest.mark.parametrize("profile", ["default", "thesis"])
def test_every_config_key_of_a_profile_has_a_row(profile: str, rows) -> None:
    keys = docgen.config_keys(load_config(profile=profile))
    assert len(keys) > 100  # the walk reached the nested sections and the detectors
    missing = sorted(keys - set(rows))
    assert not missing, f"keys of profile {profile} without a row in the reference: {missing}"


def _described_config() -> bool:
    """Whether the config's fields carry their descriptions (victimfusion.settings.reference)."""
    try:
        from victimfusion.settings import reference  # noqa: F401
    except ImportError:
        return False
    return True


# Until the config's fields carry Field(description=...) this is expected to fail;
# from then on it must pass (strict: a pass while still marked would fail too).
@pytest.mark.xfail(not _described_config(), strict=True,
                   reason="the config's fields have no Field(description=...) yet")
@pytest.mark.parametrize("profile", ["default", "thesis"])
def test_every_config_key_of_a_profile_has_a_description(profile: str, rows) -> None:
    keys = docgen.config_keys(load_config(profile=profile))
    undescribed = sorted(k for k in keys if not any(r.description for r in rows[k]))
    assert not undescribed, (
        f"{len(undescribed)} keys of profile {profile} have no Field(description=...): "
        f"{undescribed}"
    )


def test_profile_columns_show_the_profiles_values(rows) -> None:
    # the thesis profile's faces are the cascade, the default profile's YuNet
    assert any("yunet" in r.profiles.get("default", "") for r in rows["detectors.<name>.method"])
    (method,) = rows["classify.method"]
    assert method.profiles == {"default": '"evidence"', "thesis": '"thesis"'}
    assert any("0" in r.bounds for r in rows["feature_types.<name>.new_track_score"])


def test_the_cli_reference_has_every_command() -> None:
    import typer.main

    from victimfusion.cli import app

    text = docgen.cli_markdown()
    root = typer.main.get_command(app)
    ctx = type(root).context_class(root, info_name="victimfusion")
    for name in root.list_commands(ctx):
        assert f"## `victimfusion {name}`" in text, name
    assert "<code>--checkpoint</code>" in text


def test_the_scenario_reference_has_every_key() -> None:
    from victimfusion.sim.scenario import RobotSpec, Scenario

    text = docgen.scenario_markdown()
    for name, info in Scenario.model_fields.items():
        if not info.exclude:
            assert f"<code>{name}</code>" in text, name
    assert "### `robots[]`" in text
    for name in RobotSpec.model_fields:
        assert key_html(f"robots[].{name}") in text, name


def test_a_marker_of_an_unknown_generator_is_an_error() -> None:
    with pytest.raises(KeyError, match="known: cli, config, scenario, track-life-cycle, messages"):
        docgen.expand("<!-- generated: nonsense -->")


def test_the_track_life_cycle_comes_from_the_tracker() -> None:
    from victimfusion.tracking import tracker

    text = docgen.track_life_cycle_markdown()
    assert "1. **Create.**" in text and "6. **Merge**" in text
    assert "``" not in text and ":mod:" not in text and ":func:" not in text
    assert "Algorithm 1" not in text.splitlines()[0]  # the title line is the page's heading
    assert "deterministic" in text and "deterministic" in tracker.__doc__


def test_the_message_reference_has_every_field() -> None:
    from victimfusion.messages import Feature, FeatureBatch

    text = docgen.messages_markdown()
    for name in FeatureBatch.model_fields:
        assert f"<code>{name}</code>" in text, name
    for name in Feature.model_fields:
        assert key_html(f"features[].{name}") in text, name
    assert "kind frustum" in text and "kind sphere" in text  # the fov's two forms
