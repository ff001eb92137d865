"""Safe arithmetic expressions of the design specs: parsed, never ``eval``-ed.

Grammar (a subset of Python expressions, checked on the syntax tree):
numbers, ``+ - * / **``, unary ``+ -``, parentheses, the variables of the
field (``z`` and/or ``rho``), the constants ``pi`` and ``e``, and calls of the
whitelisted numpy functions in :data:`FUNCTIONS` with one argument.  Anything
else (attribute access, subscripts, other names or calls, strings, keyword
arguments, comparisons, lambdas, ...) is refused, as are exponents whose
literal value exceeds :data:`MAX_EXPONENT` and texts longer than
:data:`MAX_LENGTH`.  Errors name the field.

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
import operator

import numpy as np

from .errors import SpecError

__all__ = ["FUNCTIONS", "CONSTANTS", "MAX_EXPONENT", "MAX_LENGTH", "compile_expression"]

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

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def _literal_value(node):
    """Value of a (possibly signed) numeric literal, else None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        v = _literal_value(node.operand)
        return None if v is None else _UNARY[type(node.op)](v)
    return None


def _check(node, variables, field):
    """Raise SpecError unless ``node`` is in the grammar."""
    allowed = ", ".join(sorted(FUNCTIONS))
    if isinstance(node, ast.Expression):
        return _check(node.body, variables, field)
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise SpecError(f"{field}: constant {node.value!r} is not a number")
        return
    if isinstance(node, ast.Name):
        if node.id not in variables and node.id not in CONSTANTS:
            raise SpecError(f"{field}: unknown name {node.id!r} (allowed: {', '.join(variables)}, pi, e)")
        return
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        if isinstance(node.op, ast.Pow):
            v = _literal_value(node.right)
            if v is not None and abs(v) > MAX_EXPONENT:
                raise SpecError(f"{field}: exponent {v:g} is too large (at most {MAX_EXPONENT} in absolute value)")
            if isinstance(node.right, ast.BinOp) and isinstance(node.right.op, ast.Pow):
                raise SpecError(f"{field}: nested powers such as a**b**c are not allowed")
        _check(node.left, variables, field)
        _check(node.right, variables, field)
        return
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _check(node.operand, variables, field)
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name is None:
            raise SpecError(f"{field}: calling {ast.unparse(node.func)[:40]!r} is not allowed; "
                            "only plain functions such as sqrt(z)")
        if name not in FUNCTIONS:
            raise SpecError(f"{field}: call of {name!r} is not allowed (allowed functions: {allowed})")
        if node.keywords or len(node.args) != 1:
            raise SpecError(f"{field}: {name}() takes exactly one argument")
        return _check(node.args[0], variables, field)
    if isinstance(node, ast.Attribute):
        raise SpecError(f"{field}: attribute access is not allowed")
    raise SpecError(f"{field}: {type(node).__name__} is not allowed in an expression")


def _evaluate(node, env):
    if isinstance(node, ast.Constant):
        return np.float64(node.value)      # numpy arithmetic: overflow gives inf, not an exception
    if isinstance(node, ast.Name):
        return env[node.id] if node.id in env else CONSTANTS[node.id]
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_evaluate(node.left, env), _evaluate(node.right, env))
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](np.float64(1.0) * _evaluate(node.operand, env))
    return FUNCTIONS[node.func.id](_evaluate(node.args[0], env))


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
        Evaluates elementwise with numpy (arrays broadcast); floating point
        warnings are silenced and non-finite results are left to the caller.

    Raises
    ------
    SpecError
        If the text is not in the grammar (also a ``ValueError``).
    """
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise SpecError(f"{field}: expected an expression (text), got {type(text).__name__}")
    text = str(text)
    if len(text) > MAX_LENGTH:
        raise SpecError(f"{field}: expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError) as exc:
        raise SpecError(f"{field}: not a valid expression: {text!r} ({exc.msg if hasattr(exc, 'msg') else exc})") from None
    _check(tree, tuple(variables), field)
    body = tree.body

    def f(**values):
        unknown = set(values) - set(variables)
        if unknown:
            raise TypeError(f"unexpected variables {sorted(unknown)}")
        env = {k: np.asarray(v, dtype=float) for k, v in values.items()}
        with np.errstate(all="ignore"):
            out = _evaluate(body, env)
        shape = np.broadcast_shapes(*(np.shape(v) for v in env.values())) if env else ()
        return np.broadcast_to(np.asarray(out, dtype=float), shape).copy() if shape else np.asarray(out, float)

    f.text = text
    return f
