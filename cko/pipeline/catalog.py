"""Design catalogs: many specs in one YAML file, with catalog-wide defaults.

A catalog is a mapping with ``designs:`` (name -> spec without its ``name``)
and optional ``defaults:`` merged under every entry (nested mappings merge
key by key; the entry wins).  Each merged entry is validated against the
design schema (:mod:`cko.design.spec`), so a bad entry is refused before anything is
solved, with a message naming the design and the field.

This is the one catalog loader: the workflow (``workflow/rules/common.smk``)
calls :func:`load_catalogs` with its config's fabrication defaults.  A
catalog file is read within bounds (:func:`cko.design.spec.read_yaml`: at most
``LIMITS["catalog"]`` bytes of UTF-8, YAML without duplicate keys, bounded
with its aliases followed);
a design name is a folder name (``outputs/NAME/``), so the workflow's own
folders and files (:data:`RESERVED`) are refused as names, in any case, as
are two names differing only in case; a relative ``surface.profile`` is
resolved against the catalog file's folder and stored absolute.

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

from ..errors import SpecError
from ..inputs import shorten
from ..design.spec import read_yaml, validate_spec

__all__ = ["RESERVED", "merge_defaults", "catalog_specs", "load_catalogs"]

#: Names of the workflow's own entries of ``outputs/`` (workflow/schemas/catalog.schema.yaml): not design names.
RESERVED = ("logs", "benchmarks", "figures", "summary.csv", "summary.html", "report.html")

_SHAPE = ("a catalog is a mapping with a non-empty 'designs:' mapping of names to specs "
          "and optional 'defaults:'")


def merge_defaults(defaults, entry):
    """``entry`` over ``defaults``: nested mappings merge key by key, anything else is replaced."""
    out = copy.deepcopy(defaults)
    for key, value in entry.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_defaults(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _what(value):
    """``a list``, ``null``: what a YAML value is, for messages."""
    if value is None:
        return "null"
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean", int: "a number",
            float: "a number"}.get(type(value), f"a {type(value).__name__}")


def _resolve_profile(spec, base_dir):
    """A relative ``surface.profile`` made absolute against ``base_dir`` (in place)."""
    surface = spec.get("surface")
    if base_dir is None or not isinstance(surface, dict):
        return
    path = surface.get("profile")
    if isinstance(path, str) and path and not os.path.isabs(path):
        surface["profile"] = os.path.normpath(os.path.join(base_dir, path))


def _check_unique(name, seen, source, elsewhere=""):
    """Refuse a name already in ``seen`` (a dict ``casefolded -> name``), or one differing only in case."""
    other = seen.get(name.casefold())
    if other == name:
        raise SpecError(f"{source}: design {shorten(name)} is also in {elsewhere or 'this catalog'}")
    if other is not None:
        raise SpecError(f"{source}: design {shorten(name)}: field 'name': differs from design {shorten(other)} "
                        "only in case (their output folders clash on a case-insensitive file system)")
    seen[name.casefold()] = name


def catalog_specs(data, *, source="catalog", defaults=None, base_dir=None):
    """Validated specs of a parsed catalog: ``{name: spec}``.

    Parameters
    ----------
    data : dict
        The parsed catalog (``designs``, optional ``defaults``).
    source : str
        Where it came from, for messages.
    defaults : dict, optional
        Defaults under the catalog's own (e.g. the workflow config's fabrication block).
    base_dir : str, optional
        Folder a relative ``surface.profile`` is relative to (the catalog file's);
        the spec then holds the absolute path.  None: left as it is.

    Raises
    ------
    SpecError
        The catalog is malformed or an entry is invalid (names catalog, design and field).
    """
    designs, own = _catalog_parts(data, source)
    base = merge_defaults(defaults or {}, own)
    out, seen = {}, {}
    for key, entry in designs.items():
        name, spec = _entry_spec(key, entry, base, source)
        _check_unique(name, seen, source)
        _resolve_profile(spec, base_dir)
        out[name] = spec
    return out


def _catalog_parts(data, source):
    """The ``designs:`` mapping of a parsed catalog and its own ``defaults:`` (``{}`` if none), checked."""
    if data is None:
        raise SpecError(f"{source} is empty; {_SHAPE}")
    if not isinstance(data, dict):
        raise SpecError(f"{source} is malformed: its top level is {_what(data)}; {_SHAPE}")
    unknown = [k for k in data if k not in ("designs", "defaults")]
    if unknown:
        raise SpecError(f"{source} is malformed: unknown top-level key(s) "
                        f"{', '.join(shorten(k, 40) for k in unknown[:3])}{', ...' if len(unknown) > 3 else ''} "
                        "(allowed: designs, defaults)")
    designs = data.get("designs")
    if not isinstance(designs, dict) or not designs:
        what = ("no 'designs:'" if "designs" not in data else
                "'designs:' is empty" if not designs and isinstance(designs, (dict, type(None))) else
                f"'designs:' is {_what(designs)}")
        raise SpecError(f"{source} is malformed: {what}; {_SHAPE}")
    own = data.get("defaults")
    if own is None:
        own = {}
    elif not isinstance(own, dict):
        raise SpecError(f"{source} is malformed: 'defaults:' is {_what(own)}, not a mapping of spec fields")
    if "name" in own:
        raise SpecError(f"{source}: field 'defaults.name': a design is named by its key in 'designs:', "
                        "not by a default")
    return designs, own


def _entry_spec(key, entry, base, source):
    """``(name, spec)`` of the catalog entry ``key: entry`` merged over the defaults ``base``, validated."""
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        raise SpecError(f"{source}: design {shorten(key, 40)}: a design name is a string, not {_what(key)}")
    name = str(key)
    shown = shorten(name)
    if not isinstance(entry, dict):
        raise SpecError(f"{source}: design {shown}: a spec must be a mapping, got {type(entry).__name__}")
    if "name" in entry and entry["name"] != name:
        raise SpecError(f"{source}: design {shown}: field 'name': {shorten(entry['name'])} differs from its key")
    spec = merge_defaults(base, {**entry, "name": name})
    if spec.get("kind") == "unit":
        spec.pop("fabrication", None)          # units are analysed, never fabricated
    try:
        validate_spec(spec, name=name)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    if name.casefold() in RESERVED:
        raise SpecError(f"{source}: design {shown}: field 'name': {shown} is reserved: the workflow writes "
                        f"outputs/{name.casefold()} itself (reserved: {', '.join(RESERVED)})")
    return name, spec


def load_catalogs(paths, *, defaults=None):
    """Specs of one or several catalog files; names must be unique across them (and not differ only in case).

    Parameters
    ----------
    paths : str, os.PathLike or list of them
    defaults : dict, optional
        Defaults under every catalog's own (the workflow passes ``{"fabrication": config["fabrication"]}``).

    Raises
    ------
    SpecError
        One line naming the catalog (and the design and field): a file that
        cannot be read or parsed, a malformed catalog, an invalid entry, a
        name used twice.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not isinstance(paths, (list, tuple)) or not paths:
        raise SpecError(f"catalogs: expected a catalog path or a non-empty list of them, got {shorten(paths)}")
    out, seen, origin = {}, {}, {}
    for path in paths:
        if not isinstance(path, (str, os.PathLike)):
            raise SpecError(f"catalogs: a catalog path is a string, not {_what(path)}")
        source = f"catalog {shorten(os.fspath(path), 200)}"
        data = read_yaml(path, source, kind="catalog", what="catalog", missing="{label} cannot be read: {reason}")
        specs = catalog_specs(data, source=source, defaults=defaults,
                              base_dir=os.path.dirname(os.path.abspath(path)))
        for name in specs:
            other = seen.get(name.casefold())
            _check_unique(name, seen, source, f"an earlier catalog, {origin.get(other, '?')}")
            origin[name] = source
        out.update(specs)
    return out
