"""Design specs: loading (YAML or dict), validation against the JSON schema.

The schema is ``cko/schemas/design.schema.json``, the same file the workflow
validates catalog entries with.  Every refusal is a :class:`SpecError` whose
message names the design and the field.
"""

from __future__ import annotations

import copy
import json
import os
from importlib import resources

import yaml

from .errors import SpecError

__all__ = ["SCHEMA_PATH", "schema", "load_spec", "read_yaml", "validate_spec"]

SCHEMA_PATH = str(resources.files("cko") / "schemas" / "design.schema.json")


def schema():
    """The design-spec JSON schema (a dict)."""
    with open(SCHEMA_PATH) as f:
        return json.load(f)


def _field(path):
    return ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in path).replace(".[", "[") or "(top level)"


def validate_spec(spec: dict, *, name=None):
    """Validate ``spec`` against the schema; return a copy with defaults filled in.

    Raises
    ------
    SpecError
        ``design 'NAME': field 'FIELD': reason`` for the first problem found.
    """
    import jsonschema

    if not isinstance(spec, dict):
        raise SpecError(f"design {name or '?'}: a spec must be a mapping, got {type(spec).__name__}")
    label = spec.get("name", name) if isinstance(spec.get("name", name), str) else name
    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(spec), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if errors:
        e = errors[0]
        path = list(e.absolute_path)
        if e.validator == "additionalProperties":
            extra = sorted(set(e.instance) - set(e.schema.get("properties", {})))
            raise SpecError(f"design {label!r}: field {_field(path + [extra[0]])!r}: unknown key "
                            f"(allowed: {', '.join(sorted(e.schema.get('properties', {})))})")
        if e.validator == "required":
            missing = [k for k in e.validator_value if k not in e.instance]
            raise SpecError(f"design {label!r}: field {_field(path + [missing[0]])!r}: missing")
        raise SpecError(f"design {label!r}: field {_field(path)!r}: {e.message}")
    out = copy.deepcopy(spec)
    out.setdefault("developable", False)
    out.setdefault("heights", {})
    for t in out.get("targets", []):
        t.setdefault("h2", 0.0)
    return out


def read_yaml(path, label, unreadable="cannot read it"):
    """Parse a YAML file; :class:`SpecError` ``"<label>: <unreadable>: <reason>"`` or ``"not valid YAML at line k"``."""
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except OSError as exc:
        raise SpecError(f"{label}: {unreadable}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise SpecError(f"{label}: not valid YAML" + (f" at line {mark.line + 1}" if mark else "")) from None


def load_spec(spec, *, name=None):
    """A validated spec from a dict or a YAML/JSON file path.

    Returns
    -------
    (spec, base_dir)
        ``base_dir`` is the spec file's directory (for relative profile paths),
        or the working directory for a dict.
    """
    if isinstance(spec, (str, os.PathLike)):
        path = os.fspath(spec)
        data = read_yaml(path, f"design {name or path!r}", "cannot read the spec file")
        return validate_spec(data, name=name or os.path.basename(path)), os.path.dirname(os.path.abspath(path))
    return validate_spec(spec, name=name), os.getcwd()
