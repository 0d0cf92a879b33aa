#!/usr/bin/env python3
"""Validates every example against the request schemas openapi.yaml serves
(a scenario file against ScenarioSpec, a study against Study, a model file
(*-model.json) on the rib test's example against ScenarioSpec, a recording
in examples/recordings against Recording), and checks that
specs the server refuses for their shape are refused by the schema too.
    scripts/check_schemas.py [openapi.yaml] [examples/]"""
import glob, json, os, sys
import yaml
from jsonschema import Draft202012Validator
from referencing import Registry, Resource
from referencing.jsonschema import DRAFT202012

spec_path = sys.argv[1] if len(sys.argv) > 1 else "openapi.yaml"
ex_dir = sys.argv[2] if len(sys.argv) > 2 else "examples"
doc = yaml.safe_load(open(spec_path))
registry = Registry().with_resource("urn:openapi", Resource(doc, DRAFT202012))


def validator(name):
    return Draft202012Validator({"$ref": f"urn:openapi#/components/schemas/{name}"}, registry=registry)


scenario, study = validator("ScenarioSpec"), validator("Study")
bad = 0


def numeric_keywords(node, at="#"):
    # YAML 1.1 reads 1e-9 (no dot, unsigned exponent) as a string
    global bad
    if isinstance(node, dict):
        for k, v in node.items():
            if k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "multipleOf") \
                    and not isinstance(v, (int, float)):
                print(f"{at}/{k}: {v!r} is not a number as YAML reads it")
                bad += 1
            numeric_keywords(v, f"{at}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            numeric_keywords(v, f"{at}/{i}")


numeric_keywords(doc)
for path in sorted(glob.glob(os.path.join(ex_dir, "*.json"))):
    v = json.load(open(path))
    if path.endswith("-model.json"):
        # a model (`study run --model`): its keys on the rib test's example
        rib = json.load(open(os.path.join(ex_dir, "rib_drop.json")))
        errs = list(scenario.iter_errors({**rib, **v}))
    else:
        which = scenario if "kind" in v else study
        errs = list(which.iter_errors(v))
        if "kind" not in v:
            errs += list(scenario.iter_errors(v["scenario"]))
    for e in errs[:3]:
        print(f"{path}: {'/'.join(map(str, e.absolute_path))}: {e.message[:200]}")
    bad += bool(errs)
    print(f"{path}: {'ok' if not errs else 'INVALID'}")
# recordings (examples/recordings/*.json) against Recording; a CSV's JSON beside it
# (a recording without the CSV's channel) as well
recording = validator("Recording")
for path in sorted(glob.glob(os.path.join(ex_dir, "recordings", "*.json"))):
    v = json.load(open(path))
    errs = [e for r in (v if isinstance(v, list) else [v]) for e in recording.iter_errors(r)]
    for e in errs[:3]:
        print(f"{path}: {'/'.join(map(str, e.absolute_path))}: {e.message[:200]}")
    bad += bool(errs)
    print(f"{path}: {'ok' if not errs else 'INVALID'}")
for wrong in [{"kind": "no_such_kind"}, {"kind": "pulloff", "no_such_key": 1},
              {"kind": "pulloff", "speed_m_s": "fast"}, {"kind": "rib_drop", "ribs": {"x": 1}},
              {"kind": "pulloff", "fill": {"type": "loose_column"}}]:
    if scenario.is_valid(wrong):
        print(f"the schema accepts what the server refuses: {json.dumps(wrong)}")
        bad += 1
sys.exit(1 if bad else 0)
