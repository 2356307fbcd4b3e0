"""Write config/README.md, the documentation of every key of the config, from the schema
(workflow/schemas/config.schema.yaml): its key path, type, default and description.

    python tools/config_readme.py          # rewrites config/README.md

tests/test_readme.py checks that config/README.md is this script's output, so a key added to
the schema without regenerating the page fails the tests.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
OUT = ROOT / "config" / "README.md"

HEADER = """# The config: every key

`config/config.yaml` holds the study's settings; a file given with `--configfile` is merged
onto it key by key, and `--config key=value` sets a top-level key (e.g. `--config
scene=smoke`). Every key is checked against `workflow/schemas/config.schema.yaml` (types,
defaults, ranges) and then by `edwards.pipeline.config` (cross-field and physical limits,
listed in [docs/scenes.md](../docs/scenes.md)) before any job starts; a refusal names the key
path and the value.

This page is generated from the schema (`python tools/config_readme.py`; `tests/test_readme.py`
checks that it is up to date). `<name>` stands for a name you choose (a scene, a loading, a
knob). A key without a default must be given.

| key | type | default | meaning |
|---|---|---|---|
"""


def _type(node: dict) -> str:
    if "oneOf" in node:
        return " or ".join(_type(n) for n in node["oneOf"])
    if "enum" in node:
        return "one of " + ", ".join(f"`{v}`" for v in node["enum"])
    t = node.get("type", "")
    t = " or ".join(t) if isinstance(t, list) else t
    if t == "array" and isinstance(node.get("items"), dict) and node["items"].get("type"):
        t = f"list of {_type(node['items'])}"
    return t


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def keys(schema: dict) -> list[tuple[str, dict]]:
    """(key path, schema node) of every key, depth first in the schema's order."""
    out = []

    def walk(node, path):
        if "$ref" in node:
            node = schema["$defs"][node["$ref"].rsplit("/", 1)[1]]
        if path:
            out.append((path, node))
        for k, v in node.get("properties", {}).items():
            walk(v, f"{path}.{k}" if path else k)
        extra = node.get("additionalProperties")
        if isinstance(extra, dict):
            walk(extra, f"{path}.<name>")

    walk(schema, "")
    return out


def render(schema: dict) -> str:
    rows = []
    for path, node in keys(schema):
        default = f"`{json.dumps(node['default'])}`" if "default" in node else ""
        rows.append(
            f"| `{path}` | {_cell(_type(node))} | {_cell(default)} | "
            f"{_cell(node.get('description', ''))} |"
        )
    return HEADER + "\n".join(rows) + "\n"


def main() -> None:
    OUT.write_text(render(yaml.safe_load(SCHEMA.read_text())))
    print(f"wrote {OUT.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
