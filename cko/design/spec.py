"""Design specs: loading (YAML or dict), validation against the JSON schema.

The schema is ``cko/schemas/design.schema.json``, the same file the workflow
validates catalog entries with (through :mod:`cko.pipeline.catalog`).  Every refusal
is a :class:`SpecError` of one line, ``design 'NAME': field 'FIELD': reason``.

A spec may come from someone else, so it is read and checked within bounds:

* a spec file is read by :func:`cko.inputs.read_text` (a regular UTF-8 file of
  at most ``LIMITS["spec"]`` bytes) and parsed by
  :func:`cko.inputs.load_yaml_text` (at most ``MAX_NODES`` values and
  ``MAX_DEPTH`` levels with aliases followed, no duplicate keys, ``1e-3`` a
  number);
* a spec given as a dict is refused beyond ``MAX_DEPTH`` levels of nesting;
* the schema's messages are built here from the error's keyword, path and a
  value cut to ``MAX_ECHO`` characters (:func:`cko.inputs.shorten`): a 10 MB string is
  never echoed, nor ever rendered whole (jsonschema's own messages ``repr``
  the instance; here the instance's ``repr`` is cut);
* numbers are finite (:func:`cko.inputs.require_finite`), and the orderings
  the schema cannot state hold: ``surface.z`` and ``surface.rho_range``
  increasing, ``h2 < h1`` in every energy target, folded heights below the
  deployed ones; these are invalid specs (exit 2 of ``cko design``), not
  infeasible ones;
* a name is checked by :data:`cko.inputs.NAME_RE` in code as well as by the schema's
  pattern (anchored so that Python's ``re`` and ECMA regular expressions
  agree: ``$`` alone lets ``"abc\\n"`` through in Python).
"""

from __future__ import annotations

import copy
import itertools
import json
import os
from functools import lru_cache
from importlib import resources

from ..errors import SpecError
from .. import inputs
from ..inputs import MAX_DEPTH, MAX_ECHO, NAME_RULE, finite_float, load_yaml_text, read_text, require_finite, shorten

__all__ = ["SCHEMA_PATH", "schema", "load_spec", "read_yaml", "validate_spec", "check_name"]

SCHEMA_PATH = str(resources.files("cko") / "schemas" / "design.schema.json")

#: Schema errors looked at to choose the one reported (they are generated lazily, in schema order).
MAX_ERRORS = 1000

#: Longest list of a spec looked at by the schema: every list the schema accepts
#: is far shorter (at most 200 items), and jsonschema checks each item of a
#: list before its length (100 000 targets: ~5 s).
MAX_LIST = 10_000

#: Longest field path in a message, characters.
MAX_FIELD = 120


@lru_cache(maxsize=1)
def schema():
    """The design-spec JSON schema (a dict, read once: do not modify it)."""
    with open(SCHEMA_PATH) as f:
        return json.load(f)


@lru_cache(maxsize=1)
def _validator():
    import jsonschema

    return jsonschema.Draft202012Validator(schema())


# ------------------------------------------------------------------ echoes
class _Short:
    """Mixin: a ``repr`` cut by :func:`cko.inputs.shorten` (jsonschema's messages ``repr`` the instance)."""

    __slots__ = ()

    def __repr__(self):
        return shorten(self)


class _Str(_Short, str):
    __slots__ = ()


class _List(_Short, list):
    __slots__ = ()


class _Dict(_Short, dict):
    __slots__ = ()


class _Int(int):
    __slots__ = ()

    def __repr__(self):
        return shorten(int(self))


class _Opaque:
    """A value no schema type matches (a tuple, set, bytes, ...), its ``repr`` cut."""

    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value

    def __repr__(self):
        return shorten(self.value)


class _TooDeep(Exception):
    def __init__(self, path, reason):
        self.path, self.reason = path, reason


def _shown(value, path, depth):
    """``value`` with cheap ``repr`` everywhere jsonschema may echo it.

    :class:`_TooDeep` (with the path and the reason) past ``MAX_DEPTH`` levels,
    for a list longer than :data:`MAX_LIST`, or an integer beyond the doubles.
    """
    if depth > MAX_DEPTH:
        raise _TooDeep(path, f"nested more than {MAX_DEPTH} levels deep")
    if isinstance(value, dict):
        return _Dict((_shown_key(k), _shown(v, path + [_key(k)], depth + 1)) for k, v in value.items())
    if isinstance(value, list):
        if len(value) > MAX_LIST:
            raise _TooDeep(path, f"a list of {len(value)} items, far more than any field accepts")
        return _List(_shown(v, path + [i], depth + 1) for i, v in enumerate(value))
    if isinstance(value, str):
        return _Str(value) if len(value) > MAX_ECHO else value
    if isinstance(value, bool) or isinstance(value, float) or value is None:
        return value
    if isinstance(value, int):
        if value.bit_length() > 1024:           # beyond the doubles: as infinite as inf (and unwritable as JSON)
            raise _TooDeep(path, f"{shorten(value)} is not a finite number (beyond the range of a double)")
        return _Int(value) if value.bit_length() > 200 else value
    if isinstance(value, (tuple, set, frozenset, bytes, bytearray)):
        return _Opaque(value)
    return value


def _key(k):
    """A mapping key as an element of a field path (a non-string key shown as its cut repr)."""
    return k if isinstance(k, str) else shorten(k, 40)


def _shown_key(key):
    return _Str(key) if isinstance(key, str) and len(key) > MAX_ECHO else key


def _part(p, limit=40):
    """One element of a field path, cut."""
    if isinstance(p, str):
        return p if len(p) <= limit else p[:limit - 3] + "..."
    return shorten(p, limit)


def _field(path):
    """``surface.z[1]``: a field path for messages (every key cut to 40 characters)."""
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) and not isinstance(p, bool) else ("." if text else "") + _part(p)
        if len(text) > MAX_FIELD:
            return text[:MAX_FIELD - 3] + "..."
    return text or "(top level)"


def _label(name):
    """``'NAME'`` of a message ``design 'NAME': ...``, cut."""
    return shorten(name) if isinstance(name, str) else "'?'"


# ------------------------------------------------------------- schema errors
def _describe(error):
    """``(path, reason)`` of a jsonschema error, from its keyword, path and a cut instance."""
    path = list(error.absolute_path)
    v, value, inst = error.validator, error.validator_value, error.instance
    if isinstance(inst, _Opaque):
        inst = inst.value
    shown = shorten(inst)
    if isinstance(inst, float) and finite_float(inst) is None:
        return path, f"{shown} is not a finite number"
    if v in ("oneOf", "anyOf") and error.context:
        deeper = [c for c in error.context if c.validator != "type" or len(c.absolute_path) > len(path)]
        if deeper:
            return _describe(max(deeper, key=lambda c: len(c.absolute_path)))
        types = [t for c in error.context for t in (c.validator_value if isinstance(c.validator_value, list)
                                                    else [c.validator_value])]
        return path, f"{shown} is not of type {' or '.join(map(repr, types))}"
    if v == "additionalProperties":
        allowed = error.schema.get("properties", {})
        extra = sorted((k for k in error.instance if k not in allowed), key=lambda k: _part(k))
        return path + [_key(extra[0])], f"unknown key (allowed: {', '.join(sorted(allowed))})"
    if v == "required":
        missing = [k for k in value if k not in error.instance]
        return path + [missing[0]], "missing"
    if v == "type":
        types = value if isinstance(value, list) else [value]
        return path, f"{shown} is not of type {', '.join(map(repr, types))}"
    if v == "pattern" and path == ["name"]:
        return path, f"{shown} is not a design name: {NAME_RULE}"
    if v == "maxLength" and path == ["name"]:
        return path, f"{shorten(inst, 30)} has {len(inst)} characters: {NAME_RULE}"
    reasons = {
        "enum": lambda: f"{shown} is not one of {', '.join(map(repr, value))}",
        "const": lambda: f"{shown} is not {value!r}",
        "pattern": lambda: f"{shown} does not match {value!r}",
        "minLength": lambda: f"{shown} is shorter than {value} characters",
        "maxLength": lambda: f"{shorten(inst, 30)} has {len(inst)} characters, more than the {value} accepted",
        "minimum": lambda: f"{shown} is less than the minimum of {value}",
        "exclusiveMinimum": lambda: f"{shown} is less than or equal to the minimum of {value}",
        "maximum": lambda: f"{shown} is greater than the maximum of {value}",
        "exclusiveMaximum": lambda: f"{shown} is greater than or equal to the maximum of {value}",
        "minItems": lambda: f"{shown} has {len(inst)} item(s), fewer than the {value} required",
        "maxItems": lambda: f"{len(inst)} items, more than the {value} accepted",
    }
    if v in reasons:
        return path, reasons[v]()
    return path, f"{shown} is not valid ({v})"          # pragma: no cover (a keyword the schema does not use)


def _schema_error(spec):
    """``(field, reason)`` of the first schema error of ``spec`` (fewest path elements first), or None."""
    validator = _validator()
    errors = list(itertools.islice(validator.iter_errors(spec), MAX_ERRORS))
    if not errors:
        return None
    e = min(errors, key=lambda e: (len(e.absolute_path), [_part(p) for p in e.absolute_path]))
    path, reason = _describe(e)
    return _field(path), reason


# --------------------------------------------------------- cross-field checks
def _as_list(v):
    return list(v) if isinstance(v, list) else [v]


def _check_orderings(spec, label):
    """The orderings the schema cannot state; :class:`SpecError` naming the field."""
    def refuse(field, reason):
        raise SpecError(f"design {label}: field {field!r}: {reason}")

    surface = spec.get("surface")
    if isinstance(surface, dict):
        z = surface.get("z")
        if isinstance(z, list) and len(z) == 2 and not z[0] < z[1]:
            refuse("surface.z", f"{shorten(z)} must be increasing: [z1, z2] with z1 < z2")
        rr = surface.get("rho_range")
        if isinstance(rr, list) and len(rr) == 2 and not rr[0] < rr[1]:
            refuse("surface.rho_range", f"{shorten(rr)} must be increasing: [lo, hi] with 0 <= lo < hi")
    for k, t in enumerate(spec.get("targets") or []):
        h1, h2 = t["h1"], t.get("h2", 0.0)
        if not h2 < h1:
            refuse(f"targets[{k}].h2", f"h2 = {shorten(h2)} must be less than h1 = {shorten(h1)} "
                                       "(the folded height is below the deployed one)")
    heights, m = spec.get("heights") or {}, spec.get("layers")
    if spec.get("kind") == "surface" and isinstance(m, int):
        for key in ("deployed", "folded"):
            if key in heights and len(_as_list(heights[key])) not in (1, m):
                refuse(f"heights.{key}", f"{len(_as_list(heights[key]))} values for {m} layers")
        if "deployed" in heights and "folded" in heights:
            d, f = _as_list(heights["deployed"]), _as_list(heights["folded"])
            for i in range(max(len(d), len(f))):
                di, fi = d[i if len(d) > 1 else 0], f[i if len(f) > 1 else 0]
                if not fi < di:
                    where = f"heights.folded[{i}]" if len(f) > 1 else "heights.folded"
                    refuse(where, f"{shorten(fi)} must be less than the deployed height {shorten(di)}"
                                  + (f" of layer {i + 1}" if max(len(d), len(f)) > 1 else ""))


def check_name(name, label=None):
    """Refuse a design name (:func:`cko.inputs.check_name`: :data:`cko.inputs.NAME_RE` in full) with
    :class:`SpecError` ``design <label>: field 'name': ...``."""
    inputs.check_name(name, f"design {label or _label(name)}: field 'name'")


def validate_spec(spec: dict, *, name=None):
    """Validate ``spec`` against the schema; return a copy with defaults filled in.

    Raises
    ------
    SpecError
        ``design 'NAME': field 'FIELD': reason`` for the first problem found
        (one line, every echoed value cut to ``MAX_ECHO`` characters).
    """
    if not isinstance(spec, dict):
        raise SpecError(f"design {_label(name)}: a spec must be a mapping, got {type(spec).__name__}")
    given = spec.get("name", name)
    label = _label(given if isinstance(given, str) else name)
    try:
        shown = _shown(spec, [], 1)
    except _TooDeep as exc:
        raise SpecError(f"design {label}: field {_field(exc.path)!r}: {exc.reason}") from None
    error = _schema_error(shown)
    if error is not None:
        raise SpecError(f"design {label}: field {error[0]!r}: {error[1]}")
    require_finite(spec, f"design {label}")            # every key is a schema field now: the field names are short
    check_name(spec["name"], label)
    _check_orderings(spec, label)
    out = copy.deepcopy(spec)
    for key in ("n", "layers"):                         # JSON Schema's integers include 6.0 (and YAML's 1e3)
        if isinstance(out.get(key), float):
            out[key] = int(out[key])
    out.setdefault("developable", False)
    out.setdefault("heights", {})
    for t in out.get("targets", []):
        t.setdefault("h2", 0.0)
    return out


# ------------------------------------------------------------------- files
def read_yaml(path, label, *, kind="spec", what=None, missing="{label}: cannot read it: {reason}"):
    """Parse a YAML file of at most ``LIMITS[kind]`` bytes with the bounded loader of :mod:`cko.inputs`.

    Parameters
    ----------
    path : str or os.PathLike
    label : str
        Names the file in messages about its content (``"catalog 'c.yaml'"``).
    kind : {"spec", "catalog"}
        Size limit (:data:`cko.inputs.LIMITS`).
    what : str, optional
        Names the file's kind in messages about the file itself (default ``kind``);
        the path follows it.
    missing : str
        Message of a file that cannot be found or opened (``{label}``, ``{reason}``).

    Raises
    ------
    SpecError
        One line: the file is missing, not a regular file, too large, not
        UTF-8, not valid YAML, has duplicate keys, or expands (aliases followed) to
        too many values or too deep a nesting.
    """
    try:
        os.stat(path)
    except OSError as exc:
        raise SpecError(missing.format(label=label, reason=exc.strerror or type(exc).__name__)) from None
    except (TypeError, ValueError):
        raise SpecError(missing.format(label=label, reason="not a valid path")) from None
    return load_yaml_text(read_text(path, what or kind, kind=kind), label)


def load_spec(spec, *, name=None):
    """A validated spec from a dict or a YAML/JSON file path.

    Returns
    -------
    (spec, base_dir)
        ``base_dir`` is the spec file's directory (a relative
        ``surface.profile`` is read from there, not from the working
        directory), or the working directory for a dict.
    """
    if isinstance(spec, (str, os.PathLike)):
        path = os.fspath(spec)
        label = f"design {shorten(name) if name else shorten(path, 200)}"
        data = read_yaml(path, label, kind="spec", what="design spec",
                         missing="{label}: cannot read the spec file: {reason}")
        return validate_spec(data, name=name or os.path.basename(path)), os.path.dirname(os.path.abspath(path))
    return validate_spec(spec, name=name), os.getcwd()
