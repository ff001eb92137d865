"""Untrusted input, read within bounds: files, YAML, JSON, echoed values.

Every spec, catalog, profile table and ``design.json`` may come from someone
else.  What this module reads is bounded before it is parsed:

* only regular files (never a FIFO, a device such as ``/dev/zero``, or a
  directory), at most a stated size (:data:`LIMITS`), checked on the open
  file;
* text must be UTF-8 (a UTF-8 byte-order mark is allowed); Latin-1, UTF-16
  or broken UTF-8 is refused with the byte offset, never with the content;
* YAML whose expanded tree, aliases followed, has at most
  :data:`MAX_NODES` nodes and :data:`MAX_DEPTH` levels (an alias tree of a
  few hundred bytes expands to gigabytes; anchors and aliases as
  ``yaml.safe_dump`` writes them are fine), without recursive aliases, without
  duplicate keys (the last one would win silently), and with ``1e-3`` read as
  the number a user means (YAML 1.1 wants ``1.0e-3``);
* JSON without ``NaN``/``Infinity`` and nested at most :data:`MAX_DEPTH` deep;
* numbers finite (:func:`require_finite`, :func:`finite_number`), and a number
  given for an option a real number in its range (:func:`positive_number`:
  never a string or a bool);
* a design name one rule (:data:`NAME_RE`, :func:`check_name`), since it
  names a folder;
* values echoed in messages cut to :data:`MAX_ECHO` characters
  (:func:`shorten`).

Each refusal is one exception of the caller's class (a :class:`~cko.errors.CkoError`),
its message naming what was read and why it was refused.

Examples
--------
>>> load_yaml_text("n: 1e-3\\nm: 1.5e3", "spec")
{'n': 0.001, 'm': 1500.0}
>>> load_yaml_text("a: &x [1, 2]\\nb: *x", "spec")
{'a': [1, 2], 'b': [1, 2]}
>>> bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\\n" + "".join(
...     f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\\n" for p, c in zip("abcdef", "bcdefg"))
>>> load_yaml_text(bomb, "spec")
Traceback (most recent call last):
...
cko.errors.SpecError: spec: line 6: with its aliases followed, the YAML has more than 200000 values (aliases expand it)
>>> shorten("x" * 1000, 12)
"'xxxxxxxx..."
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from numbers import Integral, Real
from typing import NamedTuple

import yaml

from .errors import FabricationError, SpecError

__all__ = ["LIMITS", "MAX_DEPTH", "MAX_ECHO", "shorten", "read_bytes", "read_text", "load_yaml_text",
           "load_json_text", "require_finite", "finite_float", "finite_number", "Bound", "MAX_LENGTH_MM",
           "MAX_LENGTH", "positive_number", "NAME_MAX", "NAME_RE", "NAME_RULE", "is_design_name", "check_name"]

#: Largest accepted size of each kind of input file, bytes, with the reason.
#: A spec is a few hundred bytes; the 1000-design catalog of the throughput
#: benchmark is ~150 kB; a profile table of 10^5 rows is ~3 MB; the
#: design.json of a 1000-layer design with its checks is ~2 MB.  Each limit
#: leaves an order of magnitude above those and bounds memory and parse time
#: (PyYAML parses ~1 MB/s).
LIMITS = {
    "spec": 1 << 20,            # 1 MiB
    "catalog": 8 << 20,         # 8 MiB
    "profile": 16 << 20,        # 16 MiB
    "design.json": 64 << 20,    # 64 MiB
}

#: Deepest nesting of mappings and lists accepted in YAML and JSON input.  A
#: spec is 4 deep (spec -> targets -> target -> value), a catalog 6, a
#: design.json 5; 32 leaves room for growth and stops nesting bombs long
#: before Python's recursion limit.
MAX_DEPTH = 32

#: Most values (scalars, mappings, lists) a YAML document may have with its
#: aliases followed.  The largest accepted catalog (1000 designs of ~20
#: values) has ~2e4; 2e5 bounds what a few hundred bytes of aliases can
#: expand to (a 10-level alias tree: 10^10) while leaving an order of
#: magnitude for real catalogs.
MAX_NODES = 200_000

#: Longest echo of an input value in a message, characters.
MAX_ECHO = 60


def shorten(value, limit=MAX_ECHO):
    """``repr``-like text of ``value``, at most ``limit`` characters, in time bounded by ``limit``.

    Unlike ``repr``, never renders more of a value than it shows: a list of ten 10 MB strings, a
    dict nested 1000 deep or a 5000-digit integer cost ~``limit`` steps.

    Examples
    --------
    >>> shorten(["x" * 10**7] * 10, 20)
    "['xxxxxxxxxxxxxxx..."
    >>> shorten({"z": [0, 1.5]})
    "{'z': [0, 1.5]}"
    """
    parts = []
    room = [limit + 4]                          # a little more than shown: the cut is marked below

    def put(text):
        parts.append(text[:max(room[0], 0)])
        room[0] -= len(text)
        return room[0] > 0

    def walk(v):
        if room[0] <= 0:
            return False
        if isinstance(v, dict):
            if not put("{"):
                return False
            for i, (k, x) in enumerate(v.items()):
                if (i and not put(", ")) or not walk(k) or not put(": ") or not walk(x):
                    return False
            return put("}")
        if isinstance(v, (list, tuple, set, frozenset)):
            opening, closing = "[]" if isinstance(v, list) else "()" if isinstance(v, tuple) else "{}"
            if not put(opening):
                return False
            for i, x in enumerate(v):
                if (i and not put(", ")) or not walk(x):
                    return False
            return put(closing)
        if isinstance(v, str):
            return put(str.__repr__(str(v[:max(room[0], 1)])))
        if isinstance(v, (bytes, bytearray)):
            return put(repr(bytes(v[:max(room[0], 1)])))
        if isinstance(v, bool) or v is None:
            return put(repr(v))
        if isinstance(v, int):
            if v.bit_length() > 200:            # ~60 digits: int -> str is quadratic, and refused past 4300 digits
                return put(f"<an integer of {int(v.bit_length() * math.log10(2)) + 1} digits>")
            return put(int.__repr__(v))
        if isinstance(v, float):
            return put(float.__repr__(v))
        try:
            return put(repr(v))
        except Exception:                       # pragma: no cover (an exotic object's repr)
            return put(f"<{type(v).__name__}>")

    walk(value)
    text = "".join(parts)
    return text if len(text) <= limit else text[:max(limit - 3, 1)] + "..."


def read_bytes(path, label, *, kind, error=SpecError):
    """The bytes of a regular file of at most ``LIMITS[kind]`` bytes.

    Parameters
    ----------
    path : str or os.PathLike
    label : str
        What the file is, for messages (``"design 'vase': surface.profile"``).
    kind : str
        Key of :data:`LIMITS`.
    error : type
        Exception class raised on refusal.

    Raises
    ------
    error
        The file is missing, unreadable, not a regular file, or too large.
    """
    limit = LIMITS[kind]
    shown = shorten(os.fspath(path), 200)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise error(f"{label}: cannot read {shown}: {exc.strerror or exc}") from None
    except ValueError:                              # e.g. an embedded NUL byte in the path
        raise error(f"{label}: {shown} is not a valid path") from None
    if not stat.S_ISREG(st.st_mode):
        what = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise error(f"{label}: {shown} is {what}")
    if st.st_size > limit:
        raise error(f"{label}: {shown} is {st.st_size} bytes, more than the {limit} bytes accepted for a {kind}")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)     # never blocks on a FIFO swapped in after the stat
    except OSError as exc:
        raise error(f"{label}: cannot read {shown}: {exc.strerror or exc}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise error(f"{label}: {shown} is not a regular file")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise error(f"{label}: cannot read {shown}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if size > limit:
        raise error(f"{label}: {shown} is more than the {limit} bytes accepted for a {kind}")
    return b"".join(chunks)


def read_text(path, label, *, kind, error=SpecError):
    """The UTF-8 text of a regular file (see :func:`read_bytes`); the file's content is never echoed."""
    data = read_bytes(path, label, kind=kind, error=error)
    return decode_text(data, f"{label}: {shorten(os.fspath(path), 200)}", error=error)


def decode_text(data, label, *, error=SpecError):
    """``data`` decoded as UTF-8 (optional byte-order mark); :class:`error` naming the first bad byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        hint = " (it looks like UTF-16)" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise error(f"{label} is not UTF-8 text: byte {exc.start} is invalid{hint}; save it as UTF-8") from None


class _Refused(yaml.YAMLError):
    def __init__(self, message, mark):
        super().__init__(message)
        self.message, self.mark = message, mark


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader without aliases or duplicate keys, depth-bounded, reading ``1e-3`` as a float."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nested more than {MAX_DEPTH} levels deep", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_node(self):
        node = super().get_single_node()
        if node is not None:
            _check_expanded(node)
        return node

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    key = self.construct_object(key_node)
                    try:
                        duplicate = key in seen
                        seen.add(key)
                    except TypeError:                   # an unhashable key: the constructor refuses it
                        continue
                    if duplicate:
                        raise _Refused(f"duplicate key {shorten(key, 40)}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def _check_expanded(root):
    """Refuse a composed YAML graph whose tree, aliases followed, exceeds :data:`MAX_NODES` or :data:`MAX_DEPTH`,
    or that refers to itself.  Memoised per node: linear in the graph, not in the tree."""
    size, depth = {}, {}
    stack = [(root, False)]
    open_ = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        children = []
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [x for pair in node.value for x in pair]
        if done:
            open_.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_NODES:
                raise _Refused(f"with its aliases followed, the YAML has more than {MAX_NODES} values "
                               "(aliases expand it)", node.start_mark)
            if depth[key] > MAX_DEPTH:
                raise _Refused(f"with its aliases followed, the YAML is nested more than {MAX_DEPTH} levels deep",
                               node.start_mark)
            continue
        if key in size:
            continue
        if key in open_:
            raise _Refused("a YAML alias refers to the collection that contains it", node.start_mark)
        open_.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


# YAML 1.1 reads 1e-3 and 1.5e3 as strings (its floats need a dot and a signed exponent); users mean numbers.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"), list("-+.0123456789"))


def load_yaml_text(text, label, *, error=SpecError):
    """Parse YAML ``text`` with the bounded loader; :class:`error` ``"<label>: line k: <reason>"``."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except _Refused as exc:
        raise error(f"{label}: line {exc.mark.line + 1}: {exc.message}" if exc.mark else f"{label}: {exc.message}") \
            from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None)
        raise error(f"{label}: not valid YAML" + (f" at line {mark.line + 1}" if mark else "")
                    + (f" ({shorten(problem, 80)[1:-1]})" if problem else "")) from None
    except ValueError as exc:                      # an integer of more than 4300 digits
        raise error(f"{label}: a number in the YAML is too long ({shorten(str(exc), 80)[1:-1]})") from None
    except (RecursionError, MemoryError):          # pragma: no cover (the depth bound comes first)
        raise error(f"{label}: YAML nested too deeply") from None


def _reject_constant(name):
    raise ValueError(f"{name} is not a number JSON allows")


def load_json_text(text, label, *, error=SpecError):
    """Parse JSON ``text``: no ``NaN``/``Infinity``, at most :data:`MAX_DEPTH` deep; :class:`error` on refusal."""
    if _json_depth(text) > MAX_DEPTH:
        raise error(f"{label}: JSON nested more than {MAX_DEPTH} levels deep")
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{label}: not valid JSON at line {exc.lineno} column {exc.colno} ({exc.msg})") from None
    except (ValueError, RecursionError) as exc:
        raise error(f"{label}: not valid JSON ({shorten(str(exc), 80)[1:-1]})") from None


_BRACKETS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _json_depth(text):
    """Deepest bracket nesting of JSON text (strings skipped)."""
    depth = deepest = 0
    for m in _BRACKETS.finditer(text):
        tok = m.group()
        if tok in "[{":
            depth += 1
            deepest = max(deepest, depth)
            if deepest > MAX_DEPTH:
                return deepest
        elif tok in "]}":
            depth -= 1
    return deepest


def require_finite(value, label, *, error=SpecError, path=""):
    """Raise ``error`` naming the field if any number in ``value`` (nested dicts/lists) is NaN or infinite.

    Examples
    --------
    >>> require_finite({"targets": [{"h1": float("nan")}]}, "design 'x'")
    Traceback (most recent call last):
    ...
    cko.errors.SpecError: design 'x': field 'targets[0].h1': nan is not a finite number
    """
    stack = [(path, value)]
    while stack:
        where, v = stack.pop()
        if isinstance(v, float):
            finite_number(v, f"{label}: field {where or '(top level)'!r}", error=error)
        if isinstance(v, dict):
            stack.extend(((f"{where}.{k}" if where else str(k)), x) for k, x in v.items())
        elif isinstance(v, (list, tuple)):
            stack.extend((f"{where}[{i}]", x) for i, x in enumerate(v))


# ------------------------------------------------------------------ numbers a user gives
def finite_float(value, *, text=False):
    """``value`` as a float if it is a finite real number, else None: the one rule of cko for "a finite number".

    A real number is an ``int``, a ``float`` or another :class:`numbers.Real` (numpy's, ``Fraction``),
    never a ``bool`` (nor None, a string, a list); with ``text=True`` also a string that ``float`` reads
    (a command-line flag, a cell of a profile table).  Finite: not NaN or infinite, and not an integer
    beyond the doubles (~1.8e308, which ``float`` cannot convert).

    Examples
    --------
    >>> finite_float(3), finite_float(True), finite_float(float("nan")), finite_float(10 ** 400)
    (3.0, None, None, None)
    >>> finite_float("1e-3", text=True), finite_float("1e-3")
    (0.001, None)
    """
    x = _real(value, text)
    return x if x is not None and math.isfinite(x) else None


def _real(value, text):
    """``float(value)`` of a real number (a huge integer: +-inf), else None."""
    if text and isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    if isinstance(value, bool) or not isinstance(value, Real):
        return None
    try:
        return float(value)
    except OverflowError:                               # an integer beyond the doubles
        return math.inf if value > 0 else -math.inf
    except (TypeError, ValueError):                     # pragma: no cover (an exotic Real)
        return None


def finite_number(value, label=None, *, error=SpecError, text=False, what=None, finite="a finite number"):
    """``value`` as a float if it is a finite real number (:func:`finite_float`); else ``error``, one line.

    Parameters
    ----------
    label : str or None
        Where the value was read (``"design 'x': field 'h1'"``), the message's prefix.
    what : str, optional
        The value as the message shows it (default: :func:`shorten` of it).
    finite : str
        What the value is not when it is not finite (``"a finite double (...)"``).

    Raises
    ------
    error
        ``"<label>: <what> is not a number"`` or ``"<label>: <what> is not <finite>"``.

    Examples
    --------
    >>> finite_number(float("inf"), "design 'x': field 'h1'")
    Traceback (most recent call last):
    ...
    cko.errors.SpecError: design 'x': field 'h1': inf is not a finite number
    """
    x = _real(value, text)
    if x is not None and math.isfinite(x):
        return x
    shown = shorten(value) if what is None else what
    reason = f"{shown} is not a number" if x is None else f"{shown} is not {finite}"
    raise error(reason if label is None else f"{label}: {reason}")


class Bound(NamedTuple):
    """A limit of :func:`positive_number`, with the reason its refusal gives (``""``: none)."""

    value: float
    reason: str = ""


#: Largest length (mm) of any fabrication option (sheet sides, tab, kerf,
#: perforation, solid thickness, ...) and of any crease at the chosen scale:
#: 100 m.  No sheet, laser bed or printer comes near it, so a larger value is
#: a typo (or an attack: a crease of 1e300 mm overflows the layout); and up
#: to it double precision keeps the layout's rounding (~1e5 mm x 1e-16 per
#: operation) five orders below :data:`cko.tolerances.DXF_LENGTH_ATOL_MM`.
MAX_LENGTH_MM = 1e5

#: :data:`MAX_LENGTH_MM` as a :class:`Bound`, the default of :func:`positive_number`.
MAX_LENGTH = Bound(MAX_LENGTH_MM, "100 m: no sheet, laser or printer is larger")


def positive_number(value, name, *, allow_zero=False, at_least=None, at_most=MAX_LENGTH, unit="mm",
                    error=FabricationError, prefix="fabrication option"):
    """``value`` as a float if it is a number the user may give for option ``name``; else ``error``, one line.

    The one validator of every number a user gives for an option: the crease
    pattern's, the DXF's, the solids', :class:`cko.fabrication.fabricate.FabricationOptions`.
    A number is a real number (:func:`finite_float`): an ``int`` or ``float`` (or
    numpy's, a ``Fraction``), never a ``bool`` and never a string: the CLI
    converts its flags to floats, and a spec's YAML gives numbers, so ``"10"``
    is a mistake to report, not to guess at.  It must be finite and positive
    (``allow_zero``: non-negative), at least ``at_least`` when given, and at
    most ``at_most`` (default :data:`MAX_LENGTH`, 100 m: a longer length is
    absurd for paper, laser or printer; ``None`` for no bound, e.g. the scale,
    whose bound depends on the design).  A bound is a number or a
    :class:`Bound` whose reason the refusal gives.

    Raises
    ------
    error
        One line naming ``prefix`` ``name``, the range that works and the value given.

    Examples
    --------
    >>> positive_number(2, "tab_mm")
    2.0
    >>> positive_number("10", "scale_mm", at_most=None, unit="mm per unit")
    Traceback (most recent call last):
    ...
    cko.errors.FabricationError: fabrication option 'scale_mm' must be positive, got '10' (a str: give a number of mm per unit)
    """
    shown = shorten(value)
    lo, lo_why = _bound(at_least)
    hi, hi_why = _bound(at_most)
    adjective = "a non-negative number" if allow_zero else "positive"
    hint = f"a number of {unit}" + (f" up to {hi:.10g}" if hi is not None else "")
    v = _real(value, False)
    if v is None:
        raise error(f"{prefix} {name!r} must be {adjective}, got {shown} (a {type(value).__name__}: give {hint})")
    if v == math.inf and isinstance(value, Integral):   # a huge int: too large, not "not positive"
        if hi is None:
            raise error(f"{prefix} {name!r} must be a finite number of {unit}, got {shown}")
        v = hi * 2.0
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise error(f"{prefix} {name!r} must be {adjective}, got {shown} (give {hint})")
    if lo is not None and v < lo:
        raise error(f"{prefix} {name!r} must be at least {lo:.10g} {unit}{lo_why}, got {shown}")
    if hi is not None and v > hi:
        raise error(f"{prefix} {name!r} must be at most {hi:.10g} {unit}{hi_why}, got {shown}")
    return v


def _bound(b):
    """``(value, " (reason)")`` of a bound of :func:`positive_number` (``(None, "")`` for none)."""
    if b is None:
        return None, ""
    if isinstance(b, Bound):
        return b.value, f" ({b.reason})" if b.reason else ""
    return b, ""


# ------------------------------------------------------------------ design names
#: Longest design name: a name is a file and folder name (``outputs/NAME/``), whose
#: limit is 255 bytes; 100 ASCII characters leave room for suffixes and paths.
NAME_MAX = 100

#: A design name, matched with :func:`re.fullmatch` (never ``$``, which also
#: matches before a trailing newline).  The design schema
#: (``cko/schemas/design.schema.json``) and the catalog schema
#: (``workflow/schemas/catalog.schema.yaml``) state the same rule for
#: validators of other languages; ``tests/test_inputs.py`` keeps them equal.
NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,%d}" % (NAME_MAX - 1))

#: What :data:`NAME_RE` means, for messages.
NAME_RULE = (f"a design name is 1 to {NAME_MAX} ASCII letters, digits, '_', '.' or '-', starting with a letter "
             "or digit (it names the output folder)")


def is_design_name(name):
    """Whether ``name`` is a design name: a string :data:`NAME_RE` matches in full.

    Examples
    --------
    >>> is_design_name("vase-2.b"), is_design_name("abc\\n"), is_design_name("a" * 101), is_design_name(7)
    (True, False, False, False)
    """
    return isinstance(name, str) and NAME_RE.fullmatch(name) is not None


def check_name(name, label, *, error=SpecError):
    """Refuse a name that is not a design name (:func:`is_design_name`): ``error`` ``"<label>: <name> is not a
    design name: <rule>"``."""
    if not is_design_name(name):
        raise error(f"{label}: {shorten(name)} is not a design name: {NAME_RULE}")
