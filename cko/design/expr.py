"""Safe arithmetic expressions of the design specs: parsed, never ``eval``-ed.

Grammar (a subset of Python expressions, checked on the syntax tree):
numbers, ``+ - * / **``, unary ``+ -``, parentheses, the variables of the
field (``z`` and/or ``rho``), the constants ``pi`` and ``e``, and calls of the
whitelisted numpy functions in :data:`FUNCTIONS` with one argument.  Anything
else (attribute access, subscripts, other names or calls, strings, keyword
arguments, comparisons, lambdas, ...) is refused, as are exponents whose
literal value exceeds :data:`MAX_EXPONENT`, nested powers ``a**b**c``,
numbers that are not finite doubles (``1e999``, an integer of 400 digits),
texts longer than :data:`MAX_LENGTH`, trees nested deeper than
:data:`MAX_DEPTH` (a chain of ``k`` operators is ``k`` levels) and trees of
more than :data:`MAX_NODES` nodes.  Errors name the field, are one line and
echo at most :data:`~cko.inputs.MAX_ECHO` characters of the text.

Bounded work: the text is parsed with :func:`ast.parse` (its own recursion,
memory and syntax errors are refusals, its warnings are silenced), the tree's
depth and size are measured iteratively before anything walks it
recursively, and the checked tree is compiled to a postfix program that is
evaluated with an explicit stack in float64 numpy arithmetic (overflow gives
``inf``, never a Python big integer or an exception), so the work of an
evaluation is at most :data:`MAX_NODES` numpy operations.

Examples
--------
>>> f = compile_expression("3*sqrt(1 + 3*z**2/25)", ("z",), field="surface.radius")
>>> round(float(f(z=0.0)), 12)
3.0
>>> compile_expression("__import__('os')", ("z",), field="surface.radius")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
cko.errors.SpecError: surface.radius: call of '__import__' is not allowed (allowed functions: abs, acos, ...)
"""

from __future__ import annotations

import ast
import math
import operator
import warnings

import numpy as np

from ..errors import SpecError
from ..inputs import finite_float, shorten

__all__ = ["FUNCTIONS", "CONSTANTS", "MAX_EXPONENT", "MAX_LENGTH", "MAX_DEPTH", "MAX_NODES", "compile_expression"]

#: Functions a spec expression may call (one positional argument each).
FUNCTIONS = {name: getattr(np, name) for name in (
    "abs", "arccos", "arccosh", "arcsin", "arcsinh", "arctan", "arctanh", "cbrt", "cos", "cosh",
    "exp", "expm1", "log", "log10", "log1p", "log2", "sin", "sinh", "sqrt", "square", "tan", "tanh",
)}
FUNCTIONS["asin"], FUNCTIONS["acos"], FUNCTIONS["atan"] = np.arcsin, np.arccos, np.arctan

#: Named constants.
CONSTANTS = {"pi": np.pi, "e": np.e}

#: Largest absolute value of a literal exponent: ``x**1000`` overflows for any
#: length of interest, and ``9**9**9`` would exhaust memory as a Python int.
MAX_EXPONENT = 64

#: Longest accepted expression text (characters).
MAX_LENGTH = 2000

#: Deepest accepted nesting of the syntax tree (expression nodes from the root
#: to a leaf).  The paper's surfaces are 4 to 8 deep; a sum of 60 terms is 61.
#: The bound keeps every walk of the tree, and the stack of the evaluation,
#: small (``"3" + "+0"*999`` and 1998 unary minuses are refused).
MAX_DEPTH = 64

#: Most syntax-tree nodes accepted (operators, names, numbers, calls).  The
#: paper's surfaces have at most 15; each node is one numpy operation per
#: evaluation, and an implicit surface is evaluated on ~10^6 points at once.
MAX_NODES = 256

# ``**`` is numpy's ufunc for every operand, arrays and numpy scalars alike: ``operator.pow`` of two
# numpy scalars is C's ``pow`` (scalar math), which differs from the ufunc's loop in the last bit for
# about one operand in a thousand, so one point and an array of points would disagree.  ``+ - * /``
# are correctly rounded either way.
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: np.power}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}

# Opcodes of the compiled postfix program.
_PUSH, _VAR, _BIN, _UN = range(4)


def _number(node, field, source=None):
    """The float value of a numeric literal node (refused unless a finite double)."""
    value = node.value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{field}: constant {shorten(value, 40)} is not a number")
    x = finite_float(value)                         # None for inf, nan or an integer beyond the doubles
    if x is None:
        shown = (ast.get_source_segment(source, node) if source is not None else None) or "literal"
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise SpecError(f"{field}: the number {shown} is not a finite double (at most ~1.8e308 in absolute value)")
    return x


def _literal_value(node):
    """Value of a (possibly signed) finite numeric literal, else None (iterative)."""
    sign = 1.0
    while isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        if isinstance(node.op, ast.USub):
            sign = -sign
        node = node.operand
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        try:
            return sign * float(node.value)
        except OverflowError:
            return sign * math.inf
    return None


def _measure(tree, field):
    """Refuse trees deeper than :data:`MAX_DEPTH` or larger than :data:`MAX_NODES` (iteratively)."""
    nodes = 0
    stack = [(tree.body, 1)]
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if depth > MAX_DEPTH:
            raise SpecError(f"{field}: expression nested more than {MAX_DEPTH} levels deep "
                            "(a chain of k operators is k levels)")
        if nodes > MAX_NODES:
            raise SpecError(f"{field}: expression of more than {MAX_NODES} terms (names, numbers, "
                            "operators and calls)")
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node)
                     if not isinstance(child, (ast.expr_context, ast.operator, ast.unaryop, ast.boolop,
                                               ast.cmpop)))


def _check_node(node, variables, field, source):
    """Raise SpecError unless ``node`` itself (not its children) is in the grammar."""
    if isinstance(node, ast.Constant):
        _number(node, field, source)
        return
    if isinstance(node, ast.Name):
        if node.id not in variables and node.id not in CONSTANTS:
            raise SpecError(f"{field}: unknown name {shorten(node.id, 40)} "
                            f"(allowed: {', '.join(variables)}, pi, e)")
        return
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        if isinstance(node.op, ast.Pow):
            v = _literal_value(node.right)
            if v is not None and not abs(v) <= MAX_EXPONENT:
                raise SpecError(f"{field}: exponent {v:g} is too large (at most {MAX_EXPONENT} in absolute value)")
            if isinstance(node.right, ast.BinOp) and isinstance(node.right.op, ast.Pow):
                raise SpecError(f"{field}: nested powers such as a**b**c are not allowed")
        return
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name is None:
            raise SpecError(f"{field}: calling {shorten(ast.unparse(node.func), 40)} is not allowed; "
                            "only plain functions such as sqrt(z)")
        if name not in FUNCTIONS:
            raise SpecError(f"{field}: call of {shorten(name, 40)} is not allowed "
                            f"(allowed functions: {', '.join(sorted(FUNCTIONS))})")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise SpecError(f"{field}: {name}() takes exactly one argument")
        return
    if isinstance(node, ast.Attribute):
        raise SpecError(f"{field}: attribute access is not allowed")
    raise SpecError(f"{field}: {type(node).__name__} is not allowed in an expression")


def _compile(tree, variables, field, source):
    """Check every node (pre-order, iteratively) and return the postfix program of the tree."""
    program = []
    stack = [(tree.body, False)]
    while stack:
        node, done = stack.pop()
        if done:
            if isinstance(node, ast.Constant):
                program.append((_PUSH, np.float64(_number(node, field))))
            elif isinstance(node, ast.Name):
                program.append((_VAR, node.id) if node.id in variables else (_PUSH, np.float64(CONSTANTS[node.id])))
            elif isinstance(node, ast.BinOp):
                program.append((_BIN, _BINARY[type(node.op)]))
            elif isinstance(node, ast.UnaryOp):
                program.append((_UN, _UNARY[type(node.op)]))
            else:
                program.append((_UN, FUNCTIONS[node.func.id]))
            continue
        _check_node(node, variables, field, source)
        stack.append((node, True))
        if isinstance(node, ast.BinOp):
            stack.extend([(node.right, False), (node.left, False)])     # left is evaluated first
        elif isinstance(node, ast.UnaryOp):
            stack.append((node.operand, False))
        elif isinstance(node, ast.Call):
            stack.append((node.args[0], False))
    return tuple(program)


def _run(program, env):
    """Evaluate a postfix program with an explicit stack (its depth is at most the tree's)."""
    stack = []
    push, pop = stack.append, stack.pop
    for op, arg in program:
        if op == _PUSH:
            push(arg)
        elif op == _VAR:
            push(env[arg])
        elif op == _BIN:
            b = pop()
            push(arg(pop(), b))
        else:
            push(arg(pop()))
    return stack[0]


def compile_expression(text, variables, *, field):
    """Parse and check ``text``; return ``f(**values) -> ndarray``.

    Parameters
    ----------
    text : str or number
        The expression (a bare number is accepted as a constant).
    variables : tuple of str
        Names the expression may use, e.g. ``("z",)`` or ``("rho", "z")``.
    field : str
        Spec field named in error messages, e.g. ``"surface.radius"``.

    Returns
    -------
    callable
        ``f(**values)`` evaluates elementwise with numpy (arrays broadcast);
        floating point warnings are silenced and non-finite results are left
        to the caller.  ``f.point(*values)``: the same value at one point, the
        numbers in the order of ``variables``, as a Python float, without the
        cost of arrays (for root polishing one height at a time).

    Raises
    ------
    SpecError
        If the text is not in the grammar or exceeds a bound (also a ``ValueError``).
    """
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise SpecError(f"{field}: expected an expression (text), got {type(text).__name__}")
    if isinstance(text, int) and finite_float(text) is None:  # beyond the doubles (str() of 5000 digits raises)
        raise SpecError(f"{field}: the number is not a finite double (at most ~1.8e308 in absolute value)")
    text = str(text)
    source = text.strip()
    if len(text) > MAX_LENGTH:
        raise SpecError(f"{field}: expression longer than {MAX_LENGTH} characters")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")                    # SyntaxWarning, DeprecationWarning: not for the CLI
            tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise SpecError(f"{field}: not a valid expression: {shorten(text)} ({shorten(exc.msg, 80)[1:-1]})") from None
    except (RecursionError, MemoryError, OverflowError, ValueError) as exc:
        raise SpecError(f"{field}: not a valid expression: {shorten(text)} "
                        f"({type(exc).__name__}: {shorten(str(exc), 80)[1:-1]})") from None
    _measure(tree, field)
    variables = tuple(variables)
    program = _compile(tree, variables, field, source)

    names = frozenset(variables)

    def f(**values):
        if not names.issuperset(values):
            raise TypeError(f"unexpected variables {sorted(set(values) - names)}")
        env = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        shape = np.broadcast(*env.values()).shape if env else ()
        if not shape:
            env = {k: v[()] for k, v in env.items()}        # one point: numpy scalars, no array allocated
        with np.errstate(all="ignore"):
            out = np.asarray(_run(program, env), dtype=float)
        if out.shape == shape and all(out is not v for v in env.values()):
            return out                                      # a new array of the full shape: no copy
        return np.broadcast_to(out, shape).copy()

    def point(*values):
        # f at one point, the values in the order of `variables`: a Python float (no arrays made)
        env = dict(zip(variables, map(np.float64, values), strict=True))
        with np.errstate(all="ignore"):
            return float(_run(program, env))

    f.text, f.point = text, point
    return f
