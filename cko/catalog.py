"""Design catalogs: many specs in one YAML file, with catalog-wide defaults.

A catalog is a mapping with ``designs:`` (name -> spec without its ``name``)
and optional ``defaults:`` merged under every entry (nested mappings merge
key by key; the entry wins).  Each merged entry is validated against the
design schema (:mod:`cko.spec`), so a bad entry is refused before anything is
solved, with a message naming the design and the field.

Examples
--------
>>> specs = catalog_specs({"defaults": {"n": 10, "fabrication": {"scale_mm": 5}},
...                        "designs": {"u": {"kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5},
...                                    "e": {"kind": "energy", "targets": [{"h1": 0.8, "barrier": 1e-3}]}}})
>>> specs["u"]["n"], "fabrication" in specs["u"]          # units are never fabricated
(6, False)
>>> specs["e"]["n"], specs["e"]["fabrication"]
(10, {'scale_mm': 5})
"""

from __future__ import annotations

import copy
import os

from .errors import SpecError
from .spec import read_yaml, validate_spec

__all__ = ["merge_defaults", "catalog_specs", "load_catalogs"]


def merge_defaults(defaults, entry):
    """``entry`` over ``defaults``: nested mappings merge key by key, anything else is replaced."""
    out = copy.deepcopy(defaults)
    for key, value in entry.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_defaults(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def catalog_specs(data, *, source="catalog", defaults=None):
    """Validated specs of a parsed catalog: ``{name: spec}``.

    Parameters
    ----------
    data : dict
        The parsed catalog (``designs``, optional ``defaults``).
    source : str
        Where it came from, for messages.
    defaults : dict, optional
        Defaults under the catalog's own (e.g. the workflow config's fabrication block).

    Raises
    ------
    SpecError
        The catalog is malformed or an entry is invalid (names catalog, design and field).
    """
    if not isinstance(data, dict) or not isinstance(data.get("designs"), dict) or not data["designs"]:
        raise SpecError(f"{source}: a catalog is a mapping with a non-empty 'designs:' mapping of names to specs")
    unknown = set(data) - {"designs", "defaults"}
    if unknown:
        raise SpecError(f"{source}: unknown top-level key(s) {', '.join(sorted(map(str, unknown)))} "
                        "(allowed: designs, defaults)")
    base = merge_defaults(defaults or {}, data.get("defaults") or {})
    out = {}
    for name, entry in data["designs"].items():
        if not isinstance(entry, dict):
            raise SpecError(f"{source}: design {name!r}: a spec must be a mapping, got {type(entry).__name__}")
        if "name" in entry and entry["name"] != name:
            raise SpecError(f"{source}: design {name!r}: field 'name': {entry['name']!r} differs from its key")
        spec = merge_defaults(base, {**entry, "name": str(name)})
        if spec.get("kind") == "unit":
            spec.pop("fabrication", None)          # units are analysed, never fabricated
        try:
            validate_spec(spec, name=str(name))
        except SpecError as exc:
            raise SpecError(f"{source}: {exc}") from None
        out[str(name)] = spec
    return out


def load_catalogs(paths, *, defaults=None):
    """Specs of one or several catalog files; names must be unique across them."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out = {}
    for path in paths:
        data = read_yaml(path, f"catalog {os.fspath(path)!r}")
        specs = catalog_specs(data, source=f"catalog {os.fspath(path)!r}", defaults=defaults)
        clash = set(specs) & set(out)
        if clash:
            raise SpecError(f"catalog {os.fspath(path)!r}: design {sorted(clash)[0]!r} is also in an earlier catalog")
        out.update(specs)
    return out
