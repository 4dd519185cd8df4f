#!/usr/bin/env python3
"""Checks that every bundled scene validates against scenes/scene.schema.json and that the
schema rejects a known-bad scene, so the schema and the loader cannot drift apart."""
import glob, json, sys
import jsonschema

root = sys.argv[1]
schema = json.load(open(f"{root}/scenes/scene.schema.json"))
jsonschema.Draft202012Validator.check_schema(schema)
files = sorted(glob.glob(f"{root}/scenes/*/*.json"))
for f in files:
    jsonschema.validate(json.load(open(f)), schema)
bad = {"lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, -1, 1]}]}
try:
    jsonschema.validate(bad, schema)
    sys.exit("the schema accepted a negative intensity")
except jsonschema.ValidationError:
    pass
print(f"{len(files)} bundled scenes valid; a bad scene rejected")
