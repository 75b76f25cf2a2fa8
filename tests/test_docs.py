"""The key reference of scenarios/README.md names every key the schema has."""

from __future__ import annotations

from pathlib import Path

import pytest

from haic_mj.scenario import frontier, schema

README = Path(__file__).resolve().parent.parent / "scenarios" / "README.md"
SECTIONS = {
    "": schema.ScenarioModel,
    "controllers[i]": schema.ControllerEntry,
    "arc": schema.ArcStarts,
    "poses": schema.PoseStarts,
    "sensor": schema.Sensor,
    "stop": schema.Stop,
    "metrics": schema.Metrics,
    "record": schema.Record,
    "report": schema.Report,
    "frontier": frontier.Frontier,
    "frontier.classes.<name>": frontier.FrontierClass,
}


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_every_schema_key_is_documented(section):
    text = README.read_text()
    missing = [k for k in SECTIONS[section].model_fields if k != "type" and f"`{k}" not in text
               and f"`{section}.{k}`" not in text]  # fmt: skip
    assert not missing, f"scenarios/README.md does not document {section or 'top-level'} {missing}"
