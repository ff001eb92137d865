"""``design.json`` and ``fabrication.json`` read as untrusted input: bounded, typed, consistent.

A design directory may come from someone else, or have been edited by hand.
Before ``cko fabricate`` uses a ``design.json`` it is read within bounds
(:mod:`cko.inputs`: a regular file of at most ``LIMITS["design.json"]``
bytes, strict JSON) and checked:

* the top level is an object; ``name``, ``status``, ``reason`` strings,
  ``developable`` a boolean, ``spec``, ``fabrication``, ``fit``, ``solver``
  objects, ``checks`` a list of objects; ``spec.fabrication`` as the design
  schema says (``cko/schemas/design.schema.json``, read at run time);
* ``n`` an integer in the schema's range, at most :func:`max_fabrication_cells`
  cells in all (the largest design the schema admits);
* every layer's ``b, a, c, beta, h1, phi1, h2, phi2`` finite numbers
  (``d, h0, phi0, barrier`` finite or null), lengths positive,
  ``0 < beta < pi``, ``h1 > 0``, ``h2 >= 0``, every cell a valid unit, both
  designed states zero-energy states of the cell (crease lengths ``c`` and
  ``d`` to :data:`cko.tolerances.DESIGN_RECORD_STRAIN_RTOL`);
* consecutive layers share their ring (``a_i == b_{i+1}``) and the rings
  agree with the layers (``radius = ring_radius(b, n)``,
  ``z = z0 + cumsum(h1)``, ``twist = cumsum(phi1)``), to
  :data:`cko.tolerances.DESIGN_RECORD_RTOL`.

Every refusal is one :class:`~cko.errors.FabricationError` naming the file
and the field: ``DIR/design.json: field 'layers[2].a': ...``.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from ..errors import CkoError, FabricationError
from ..inputs import finite_float, is_design_name, load_json_text, read_text, shorten
from ..status import NOT_MADE

__all__ = ["DESIGN_FILE", "RECORD_FILE", "max_fabrication_cells", "SCHEMA_BOUND", "read_json_object", "design_path", "read_design",
           "design_tessellation", "check_design", "read_fabrication_record", "not_made", "NOT_MADE"]

DESIGN_FILE = "design.json"
RECORD_FILE = "fabrication.json"

def max_fabrication_cells():
    """Most cells (layers x cells per layer) ``cko fabricate`` accepts: the largest design the design schema
    admits, its ``n`` maximum times its most layers (``layers`` or ``targets``), read at run time.

    200 x 200 = 40000 cells today; a fabricate takes ~5 ms per cell here
    (100 x 100 strips: 49 s, 430 MB), so the bound keeps a run to minutes,
    inside the workflow's 30-minute ``fabricate_design`` budget, while every
    design ``cko design`` can make is accepted.
    """
    props = _schema()["properties"]
    layers = max(int(props.get("layers", {}).get("maximum", 1)), int(props.get("targets", {}).get("maxItems", 1)))
    return int(props["n"]["maximum"]) * layers


#: ``max_cells`` of :func:`design_tessellation`: :func:`max_fabrication_cells`.
SCHEMA_BOUND = "schema"

#: Number fields of a layer that must be finite numbers, and those that may also be null.
LAYER_NUMBERS = ("b", "a", "c", "beta", "h1", "phi1", "h2", "phi2")
LAYER_OPTIONAL = ("d", "h0", "phi0", "barrier")
RING_NUMBERS = ("z", "radius", "twist")


def _refuse(label, field, reason):
    raise FabricationError(f"{label}: field {field!r}: {reason}")


def _type_name(value):
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null",
            int: "a number", float: "a number"}.get(type(value), type(value).__name__)


def _shown(path):
    """A path for a message: as it is, or cut to 200 characters."""
    p = os.fspath(path)
    return p if len(p) <= 200 else shorten(p, 200)[1:-1]


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def read_json_object(path, *, what="design.json", error=FabricationError):
    """The JSON object in ``path`` (bounded, strict JSON); ``error`` if unreadable or not an object.

    One exception to strict JSON: a check's ``value`` or ``tolerance`` (``checks[i].value``) written as
    ``Infinity`` or ``NaN`` by an earlier cko (a failed check's measure: never used, only shown) is read as
    ``null``; anywhere else the refusal names the field.
    """
    text = read_text(path, "cannot fabricate", kind="design.json", error=error)
    shown = _shown(path)
    try:
        doc = load_json_text(text, shown, error=error)
    except error:
        doc = _tolerate_check_constants(text, shown, error)  # NaN or Infinity: name the field, or a check's
        if doc is None:
            raise
    if not isinstance(doc, dict):
        raise error(f"{shown}: top level is {_type_name(doc)}, not an object: not a cko {what}")
    return doc


class _Constant:
    def __init__(self, name):
        self.name = name


_CHECK_NUMBER = re.compile(r"^checks\[\d+\]\.(value|tolerance)$")


def _tolerate_check_constants(text, label, error):
    """``text`` parsed with its ``NaN``/``Infinity`` as ``None`` when all are check values; else raise ``error``
    naming the first other field holding one; ``None`` when ``text`` is not JSON with constants at all."""
    import json

    try:
        doc = json.loads(text, parse_constant=_Constant)    # the depth was checked by load_json_text
    except (ValueError, RecursionError):
        return None
    found = False
    stack = [("", doc, None, None)]
    while stack:
        where, v, parent, key = stack.pop()
        if isinstance(v, _Constant):
            if not _CHECK_NUMBER.match(where):
                raise error(f"{label}: field {where or '(top level)'!r}: {v.name} is not a number JSON allows")
            parent[key] = None
            found = True
        elif isinstance(v, dict):
            stack.extend(reversed([(f"{where}.{k}" if where else str(k), x, v, k) for k, x in v.items()]))
        elif isinstance(v, list):
            stack.extend(reversed([(f"{where}[{i}]", x, v, i) for i, x in enumerate(v)]))
    return doc if found else None


def _schema():
    from .spec import schema

    return schema()


def check_design(design, label):
    """Check the types of the top-level fields of a design.json object (not its geometry); raise or return None."""
    for key, kind, name in (("name", str, "a string"), ("kind", str, "a string"), ("status", str, "a string"),
                            ("reason", str, "a string"), ("developable", bool, "a boolean"),
                            ("spec", dict, "an object"), ("fabrication", dict, "an object"),
                            ("fit", dict, "an object"), ("solver", dict, "an object"), ("checks", list, "a list")):
        if key in design and not isinstance(design[key], kind):
            _refuse(label, key, f"{_type_name(design[key])}, not {name}")
    name = design.get("name")
    if name is not None and not is_design_name(name):
        _refuse(label, "name", f"{shorten(name)} is not a design name (the design schema's 'name')")
    for i, c in enumerate(design.get("checks", [])):
        if not isinstance(c, dict):
            _refuse(label, f"checks[{i}]", f"{_type_name(c)}, not an object")
    fab = design.get("spec", {}).get("fabrication")
    if fab is not None:
        _check_fabrication_spec(fab, label)


def _check_fabrication_spec(fab, label):
    """``spec.fabrication`` against the design schema's ``fabrication`` block."""
    import jsonschema

    sub = _schema()["properties"]["fabrication"]
    errors = sorted(jsonschema.Draft202012Validator(sub).iter_errors(fab), key=lambda e: list(map(str, e.path)))
    if not errors:
        return
    e = errors[0]
    where = "spec.fabrication" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in e.path)
    if e.validator == "additionalProperties":
        extra = sorted(set(e.instance) - set(sub.get("properties", {})), key=str)
        _refuse(label, f"{where}.{shorten(extra[0], 40)[1:-1]}", "unknown fabrication option")
    if e.validator == "type" and e.path == () and not isinstance(fab, dict):
        _refuse(label, where, f"{_type_name(fab)}, not an object")
    shown = shorten(e.instance)
    rule = {"enum": lambda: f"one of {', '.join(map(str, e.validator_value))}",
            "type": lambda: f"of type {e.validator_value}",
            "exclusiveMinimum": lambda: f"> {e.validator_value}", "minimum": lambda: f">= {e.validator_value}",
            "oneOf": lambda: "a size: 'WxH' in mm, a name such as A3, or [W, H]"}.get(e.validator)
    reason = f"{shown} is not {rule()}" if rule else shorten(e.message, 120)[1:-1]
    _refuse(label, where, reason)


def design_path(directory):
    """``directory/design.json``; :class:`FabricationError` if ``directory`` is not a directory or has none."""
    directory = os.fspath(directory)
    path = os.path.join(directory, DESIGN_FILE)
    if not os.path.lexists(directory) or (os.path.isdir(directory) and not os.path.lexists(path)):
        raise FabricationError(f"{_shown(path)} not found: run `cko design SPEC --out {_shown(directory)}` first")
    if not os.path.isdir(directory):
        raise FabricationError(f"{_shown(directory)} is not a directory: give the directory `cko design --out` "
                               "wrote")
    return path


def not_made(design):
    """Whether a design.json object records a design that was not made (``status`` in
    :data:`cko.status.NOT_MADE`: infeasible, invalid or error)."""
    return isinstance(design.get("status"), str) and design["status"] in NOT_MADE


def read_design(directory):
    """The design.json object of ``directory``, read within bounds, its top-level fields type-checked.

    Raises
    ------
    FabricationError
        ``directory`` or its design.json is missing, not what it should be, or malformed.
    """
    path = design_path(directory)
    design = read_json_object(path)
    check_design(design, path)
    return design


def _number(label, field, value, *, nullable=False):
    if value is None and nullable:
        return math.nan
    if not _is_number(value):
        _refuse(label, field, f"{shorten(value) if isinstance(value, str) else _type_name(value)}, not a number")
    x = finite_float(value)                        # None for NaN, inf or a JSON integer beyond the doubles
    if x is None:
        _refuse(label, field, f"{shorten(value)} is not a finite number")
    return x


def design_tessellation(design, label="design.json", *, max_cells=SCHEMA_BOUND):
    """The :class:`~cko.design.tessellation.Tessellation` of a design.json object, after checking its integrity.

    Parameters
    ----------
    design : dict
        A design.json object (:meth:`cko.design.DesignResult.to_dict`).
    label : str
        The file, for messages.
    max_cells : int, None or ``"schema"``
        Most cells accepted (``None``: no bound; default: :func:`max_fabrication_cells`).

    Raises
    ------
    FabricationError
        A field is missing, of the wrong type, out of range or inconsistent
        (the message names the field).
    """
    from .. import tolerances as tol
    from .tessellation import Tessellation

    if not isinstance(design, dict):
        raise FabricationError(f"{label}: top level is {_type_name(design)}, not an object")
    n = _cell_count(design, label)
    layers = _layer_list(design, label, n, max_cells)
    m = len(layers)
    cols = _layer_columns(layers, label)
    rtol = tol.DESIGN_RECORD_RTOL
    _check_shared_rings(cols, label, rtol)
    ring = _ring_columns(design, label, m)
    edges = np.append(cols["b"], cols["a"][-1])
    z0 = ring["z"][0]
    _check_rings(ring, cols, edges, n, label, rtol)
    t = Tessellation(n, edges, cols["c"], cols["beta"], cols["h1"], cols["phi1"], cols["h2"], cols["phi2"], z0)
    try:
        u = t.units                                # every cell a valid unit
    except CkoError as exc:
        text = re.sub(r"\(unit (\d+)\)", r"(layers[\1])", str(exc))
        raise FabricationError(f"{label}: field 'layers': {text}") from None
    _check_states(t, u, label, tol.DESIGN_RECORD_STRAIN_RTOL)
    return t


def _cell_count(design, label):
    """``design["n"]``, checked: an integer in the design schema's range."""
    props = _schema()["properties"]["n"]
    lo, hi = int(props.get("minimum", 3)), int(props["maximum"])
    if "n" not in design:
        _refuse(label, "n", "missing")
    n = design["n"]
    if not isinstance(n, int) or isinstance(n, bool):
        _refuse(label, "n", f"{shorten(n)} is not an integer" if _is_number(n) or isinstance(n, str)
                else f"{_type_name(n)}, not an integer")
    if not lo <= n <= hi:
        _refuse(label, "n", f"{shorten(n)} is outside {lo} <= n <= {hi} (the design schema's range)")
    return n


def _layer_list(design, label, n, max_cells):
    """``design["layers"]``, checked: a non-empty list of at most ``max_cells`` cells (of ``n`` each)."""
    layers = design.get("layers")
    if not isinstance(layers, list) or not layers:
        _refuse(label, "layers", "missing" if layers is None else
                "an empty list" if isinstance(layers, list) else f"{_type_name(layers)}, not a list of layers")
    m = len(layers)
    if max_cells == SCHEMA_BOUND:
        max_cells = max_fabrication_cells()
    if max_cells is not None and m * n > max_cells:
        _refuse(label, "layers", f"{m} layers x {n} cells = {m * n} cells, more than the {max_cells} cko fabricate "
                "accepts")
    return layers


def _layer_columns(layers, label):
    """:data:`LAYER_NUMBERS` of every layer as ``(m,)`` columns, each a finite number in its range."""
    cols = {k: np.empty(len(layers)) for k in LAYER_NUMBERS}
    for i, layer in enumerate(layers):
        where = f"layers[{i}]"
        if not isinstance(layer, dict):
            _refuse(label, where, f"{_type_name(layer)}, not an object")
        for k in LAYER_NUMBERS:
            if k not in layer:
                _refuse(label, f"{where}.{k}", "missing")
            cols[k][i] = _number(label, f"{where}.{k}", layer[k])
        for k in LAYER_OPTIONAL:
            if k in layer:
                _number(label, f"{where}.{k}", layer[k], nullable=True)
        for k, ok, cond in (("b", cols["b"][i] > 0, "> 0"), ("a", cols["a"][i] > 0, "> 0"),
                            ("c", cols["c"][i] > 0, "> 0"), ("beta", 0 < cols["beta"][i] < math.pi, "in (0, pi)"),
                            ("h1", cols["h1"][i] > 0, "> 0"), ("h2", cols["h2"][i] >= 0, ">= 0")):
            if not ok:
                _refuse(label, f"{where}.{k}", f"{layer[k]!r} is not {cond}")
    return cols


def _check_shared_rings(cols, label, rtol):
    """Consecutive layers share their ring: ``a_i == b_{i+1}`` to ``rtol``."""
    a, b = cols["a"], cols["b"]
    for i in range(len(a) - 1):
        if abs(a[i] - b[i + 1]) > rtol * max(a[i], b[i + 1]):
            _refuse(label, f"layers[{i}].a", f"{float(a[i])!r} differs from layers[{i + 1}].b = {float(b[i + 1])!r}: consecutive "
                    f"layers share a ring (relative tolerance {rtol:g})")


def _ring_columns(design, label, m):
    """:data:`RING_NUMBERS` of the ``m + 1`` rings of ``design["rings"]`` as ``(m + 1,)`` columns of finite numbers."""
    rings = design.get("rings")
    if not isinstance(rings, list) or len(rings) != m + 1:
        _refuse(label, "rings", "missing" if rings is None else
                f"{len(rings)} rings for {m} layers (there are m + 1)" if isinstance(rings, list)
                else f"{_type_name(rings)}, not a list of rings")
    ring = {k: np.empty(m + 1) for k in RING_NUMBERS}
    for i, r in enumerate(rings):
        if not isinstance(r, dict):
            _refuse(label, f"rings[{i}]", f"{_type_name(r)}, not an object")
        for k in RING_NUMBERS:
            if k not in r:
                _refuse(label, f"rings[{i}].{k}", "missing")
            ring[k][i] = _number(label, f"rings[{i}].{k}", r[k])
    return ring


def _check_rings(ring, cols, edges, n, label, rtol):
    """The rings agree with the layers: ``radius = ring_radius(b, n)``, ``z = z0 + cumsum(h1)``,
    ``twist = cumsum(phi1)``, to ``rtol``."""
    from ..model.unit import ring_radius

    m = len(edges) - 1
    z0 = ring["z"][0]
    with np.errstate(all="ignore"):                # huge values: the comparison refuses inf
        expected = {"radius": ring_radius(edges, n), "z": z0 + np.concatenate([[0.0], np.cumsum(cols["h1"])]),
                    "twist": np.concatenate([[0.0], np.cumsum(cols["phi1"])])}
        scales = {"radius": np.abs(expected["radius"]),
                  "z": np.full(m + 1, max(float(np.max(np.abs(expected["z"]))), float(np.sum(cols["h1"])))),
                  "twist": np.full(m + 1, max(float(np.max(np.abs(expected["twist"]))), math.pi))}
        for k, what in (("radius", "ring_radius(b, n)"), ("z", "rings[0].z + the sum of the layers' h1 below"),
                        ("twist", "the sum of the layers' phi1 below")):
            bad = ~(np.abs(ring[k] - expected[k]) <= rtol * scales[k])
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                _refuse(label, f"rings[{i}].{k}", f"{float(ring[k][i])!r} differs from {what} = {float(expected[k][i])!r} "
                        f"(relative tolerance {rtol:g})")


def _check_states(t, u, label, rtol):
    """Both designed states of every layer are zero-energy states of its cell: crease lengths ``c`` and ``d``."""
    from ..model.energy import crease_lengths

    for k, h, phi in (("1", t.h1, t.phi1), ("2", t.h2, t.phi2)):
        with np.errstate(all="ignore"):            # huge values: the comparison refuses inf and nan
            ct, dt = crease_lengths(u, h, phi)
            strain = np.maximum(np.abs(ct - u.c) / u.c, np.abs(dt - u.d) / u.d)
        bad = ~(strain <= rtol)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            _refuse(label, f"layers[{i}]", f"(h{k}, phi{k}) = ({float(h[i])!r}, {float(phi[i])!r}) is not a "
                    f"zero-energy state of the layer's cell (b, a, c, beta): its crease lengths differ from c and d by "
                    f"{float(strain[i]):.3g} relative (tolerance {rtol:g})")


def read_fabrication_record(directory):
    """``directory/fabrication.json`` (an object), or ``None`` when there is none.

    Raises
    ------
    FabricationError
        The file exists but cannot be read, is not strict JSON or not an
        object, or its ``files`` is not a list of strings.
    """
    path = os.path.join(os.fspath(directory), RECORD_FILE)
    if not os.path.lexists(path):
        return None
    record = read_json_object(path, what="fabrication.json")
    files = record.get("files", [])
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise FabricationError(f"{_shown(path)}: field 'files': not a list of file names (delete the file "
                               "to start afresh)")
    return record
