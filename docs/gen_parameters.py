"""Regenerate the parameter tables of docs/scene-format.md from the schemas (run after adding one)."""
import os

from pasph.core.config import BASE_SCHEMA, PHYSICS_SCHEMA, schema_table
from pasph.scenes import SCENES

PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scene-format.md")
START = "sections, with their base defaults:\n"
END = "## Conventions"


def tables():
    parts = ["", schema_table(BASE_SCHEMA),
             "\nSections a scene has only when it declares that physics (`gravity`, `cosmology`, `shock_tracking`, `external_gravity`, `cooling`):\n",
             schema_table(PHYSICS_SCHEMA)]
    for name in sorted(SCENES):
        cls = SCENES[name]
        parts.append(f"\n### `{name}`: {cls.summary}\n")
        if cls.defaults:
            changed = ", ".join(f"`{s}.{k} = {v!r}`" for s, e in cls.defaults.items() for k, v in e.items())
            parts.append(f"Defaults it changes: {changed}.\n")
        if len(cls.physics) > 1:
            parts.append(f"Physics it declares: {', '.join(cls.physics)}.\n")
        parts.append(schema_table({"initial": cls.initial}))
    return "\n".join(parts) + "\n\n"


def main():
    doc = open(PATH).read()
    start = doc.index(START) + len(START)
    end = doc.index(END)
    with open(PATH, "w") as fh:
        fh.write(doc[:start] + tables() + doc[end:])


if __name__ == "__main__":
    main()
