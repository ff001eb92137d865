# Helpers of the cko workflow: the catalog, validated before any job runs.
import re

import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from cko.catalog import merge_defaults
from cko.errors import SpecError
from cko.spec import SCHEMA_PATH, validate_spec


validate(config, "../schemas/config.schema.yaml")


def catalog_paths():
    c = config["catalog"]
    return c if isinstance(c, list) else [c]


def load_entries():
    """Every catalog entry, name -> spec, each checked with the design schema of `cko design`."""
    entries = {}
    for path in catalog_paths():
        try:
            with open(path) as f:
                data = yaml.safe_load(f)
        except (OSError, yaml.YAMLError) as exc:
            raise WorkflowError(f"catalog {path!r} cannot be read: {exc}")
        try:
            validate(data, "../schemas/catalog.schema.yaml")
        except WorkflowError as exc:
            raise WorkflowError(f"catalog {path!r} is malformed (a mapping with 'designs:' and optional "
                                f"'defaults:'; names of letters, digits, '_', '.', '-'):\n{exc}")
        base = merge_defaults({"fabrication": config.get("fabrication", {})}, data.get("defaults") or {})
        for name, entry in data["designs"].items():
            if name in entries:
                raise WorkflowError(f"catalog {path!r}: design {name!r} is also in an earlier catalog")
            spec = merge_defaults(base, {**entry, "name": name})
            if spec.get("kind") == "unit":
                spec.pop("fabrication", None)
            try:
                validate(spec, SCHEMA_PATH)
            except WorkflowError:
                try:                              # the same schema: say which design and field, in one line
                    validate_spec(spec, name=name)
                except SpecError as exc:
                    raise WorkflowError(f"catalog {path!r}: {exc}")
                raise
            entries[name] = spec
    return entries


ENTRIES = load_entries()
UNITS = [k for k, v in ENTRIES.items() if v["kind"] == "unit"]        # catalog order
DESIGNS = [k for k, v in ENTRIES.items() if v["kind"] != "unit"]


def _alternatives(names):
    return "|".join(re.escape(n) for n in names) or "(?!x)x"


wildcard_constraints:
    design=_alternatives(DESIGNS),
    unit=_alternatives(UNITS),
