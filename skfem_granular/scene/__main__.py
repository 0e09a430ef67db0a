"""python -m skfem_granular.scene [--markdown | --json]: the scene schema as text,
as the docs table (docs/scenes.md) or as JSON Schema."""
import json
import sys

from skfem_granular.scene.schema import json_schema, schema_markdown, schema_text

arg = sys.argv[1] if len(sys.argv) > 1 else ""
print(schema_markdown() if arg == "--markdown" else json.dumps(json_schema(), indent=2, ensure_ascii=False)
      if arg == "--json" else schema_text())
