"""A small printer from the package's float cores (plain Python functions of constants
NamedTuples) to C99 functions, so the generated controller is the law's own source.

The subset is what numba compiles in the cores: scalar arithmetic, tuples, ``if``/``elif``,
``for ... in range``, ``while``, conditional expressions and the backend names (``sin, cos,
fmin, fmax, where_greater, abs``).  Arguments bound to constants (the NamedTuples) are folded
in as literals printed with ``repr`` precision; the others become C parameters, tuple results
become output pointers.  What it does not know it refuses with the construct's line.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CPrinter", "REAL", "INT", "array_of", "CPrinterError"]

#: Scalar types of the printer: the module's real type and C int.
REAL = "real"
INT = "int"

_C_KEYWORDS = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
    "union", "unsigned", "void", "volatile", "while", "bool", "class", "new", "delete",
    "this", "template", "public", "private", "operator", "namespace", "true", "false",
}  # fmt: skip


class CPrinterError(ValueError):
    """A construct of a core function the printer does not translate."""


def array_of(length: int) -> tuple:
    """The type of a real array of ``length`` entries."""
    return ("array", int(length))


def _is_array(t) -> bool:
    return isinstance(t, tuple) and t[0] == "array"


@dataclass
class _Value:
    code: str  # C expression
    type: object  # REAL, INT, or array_of(n)
    const: object = None  # the Python value when the expression is a constant
    is_const: bool = False


@dataclass
class _Function:
    name: str
    source: str
    returns: list = field(default_factory=list)  # types of the tuple's entries, or one type
    single: bool = False  # one scalar result (a C return value) rather than a tuple


class CPrinter:
    """Prints core functions as ``static`` C functions for one real type.

    ``real``: the C type name of reals (a typedef of the module); ``float32``: print literals
    with an ``f`` suffix and call the float math (``sinf``).  :meth:`function` returns the C
    name of a specialisation and records its source; :attr:`sources` lists every printed
    function, callees first.
    """

    def __init__(self, real: str = "bzc_real", *, float32: bool = False, prefix: str = "bzc_"):
        self.real = real
        self.float32 = float32
        self.prefix = prefix
        self.sources: list = []
        self._done: dict = {}

    # ---- literals -----------------------------------------------------------------------
    def literal(self, value) -> str:
        """A Python number as a C literal of the module's real type (``repr`` precision)."""
        if isinstance(value, bool):
            return "1" if value else "0"
        if isinstance(value, int):
            return str(value)
        value = float(value)
        if math.isinf(value):
            return "INFINITY" if value > 0 else "(-INFINITY)"
        if math.isnan(value):
            raise CPrinterError(f"a NaN constant cannot be printed ({value!r})")
        text = repr(value)
        if self.float32:
            text += "f"
        return text if value >= 0 else f"({text})"

    def _math(self, name: str) -> str:
        return name + ("f" if self.float32 else "")

    def ctype(self, t) -> str:
        return self.real if t == REAL else "int"

    # ---- functions ----------------------------------------------------------------------
    def function(self, fn, constants: dict, params: dict) -> _Function:
        """Print ``fn`` with ``constants`` (argument name -> Python value) folded in and
        ``params`` (argument name -> REAL, INT or array_of(n)) as C parameters."""
        key = (fn.__name__, repr(sorted(constants.items())), repr(sorted(params.items())))
        if key in self._done:
            return self._done[key]
        name = self.prefix + fn.__name__
        count = sum(1 for k in self._done if k[0] == fn.__name__)
        if count:
            name += f"_{count}"
        body = _Body(self, fn, constants, params)
        out = _Function(name, "", body.returns, body.single)
        args = []
        for arg in body.arg_names:
            if arg in params:
                t = params[arg]
                const = "" if arg in body.written else "const "
                args.append(
                    f"{const}{self.real} *{_c_name(arg)}"
                    if _is_array(t)
                    else f"{self.ctype(t)} {_c_name(arg)}"
                )
        scalar_return = None
        if body.single:
            scalar_return = self.ctype(body.returns[0])
        else:
            for i, t in enumerate(body.returns):
                args.append(
                    f"{self.real} *bzc_r{i}" if _is_array(t) else f"{self.ctype(t)} *bzc_r{i}"
                )
        head = f"static {scalar_return or 'void'} {name}({', '.join(args) or 'void'})"
        doc = (inspect.getdoc(fn) or "").splitlines()[0]
        out.source = f"/* {fn.__module__}.{fn.__name__}: {doc} */\n{head}\n{{\n{body.text()}}}\n"
        self.sources.append(out.source)
        self._done[key] = out
        return out


def _c_name(name: str) -> str:
    return name + "_" if name in _C_KEYWORDS else name


class _Body:
    """One function's translation."""

    def __init__(self, printer: CPrinter, fn, constants: dict, params: dict):
        self.p = printer
        self.fn = fn
        self.globals = fn.__globals__
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
        self.node = tree.body[0]
        self.arg_names = [a.arg for a in self.node.args.args]
        unknown = set(self.arg_names) - set(constants) - set(params)
        if unknown:
            raise CPrinterError(
                f"{fn.__name__}: arguments {sorted(unknown)} neither bound nor typed"
            )
        self.consts = dict(constants)
        self.types = {n: t for n, t in params.items()}  # names in scope -> type
        self.locals: dict = {}  # declared locals -> type
        self.returns: list = []
        self.single = False
        self.lines: list = []
        self.tables: list = []
        self.written: set = set()  # array arguments the body writes into (not const)
        self._stmts(self.node.body, 1)

    def text(self) -> str:
        decls = []
        for name, t in self.locals.items():
            if _is_array(t):
                decls.append(f"    {self.p.real} {_c_name(name)}[{max(t[1], 1)}];\n")
            else:
                decls.append(f"    {self.p.ctype(t)} {_c_name(name)};\n")
        return "".join(self.tables) + "".join(decls) + "".join(self.lines)

    def _fail(self, node, what: str):
        raise CPrinterError(
            f"{self.fn.__module__}.{self.fn.__name__}, line "
            f"{getattr(node, 'lineno', '?')}: {what} is not in the printer's subset"
        )

    def _emit(self, depth: int, line: str):
        self.lines.append("    " * depth + line + "\n")

    # ---- statements ---------------------------------------------------------------------
    def _stmts(self, body, depth):
        for st in body:
            self._stmt(st, depth)

    def _stmt(self, st, depth):
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            return  # docstring
        if isinstance(st, ast.Assign):
            if len(st.targets) != 1:
                self._fail(st, "chained assignment")
            return self._assign(st.targets[0], st.value, depth, st)
        if isinstance(st, ast.AugAssign):
            op = _BINOPS.get(type(st.op))
            if op is None:
                self._fail(st, "this augmented assignment")
            target = self._target(st.target, None, st)
            value = self._expr(st.value)
            return self._emit(depth, f"{target} {op}= {value.code};")
        if isinstance(st, ast.If):
            test = self._expr(st.test)
            if test.is_const:
                return self._stmts(st.body if test.const else st.orelse, depth)
            self._emit(depth, f"if ({_strip(test.code)}) {{")
            self._stmts(st.body, depth + 1)
            if st.orelse:
                self._emit(depth, "} else {")
                self._stmts(st.orelse, depth + 1)
            return self._emit(depth, "}")
        if isinstance(st, ast.For):
            return self._for(st, depth)
        if isinstance(st, ast.While):
            test = self._expr(st.test)
            self._emit(depth, f"while ({_strip(test.code)}) {{")
            self._stmts(st.body, depth + 1)
            return self._emit(depth, "}")
        if isinstance(st, ast.Return):
            return self._return(st, depth)
        if isinstance(st, ast.Continue):
            return self._emit(depth, "continue;")
        if isinstance(st, ast.Break):
            return self._emit(depth, "break;")
        self._fail(st, type(st).__name__)

    def _for(self, st, depth):
        if not (
            isinstance(st.target, ast.Name)
            and isinstance(st.iter, ast.Call)
            and isinstance(st.iter.func, ast.Name)
            and st.iter.func.id == "range"
            and not st.orelse
        ):
            self._fail(st, "a loop other than 'for name in range(...)'")
        bounds = [self._expr(a) for a in st.iter.args]
        if len(bounds) == 1:
            lo, hi = "0", bounds[0].code
        elif len(bounds) == 2:
            lo, hi = bounds[0].code, bounds[1].code
        else:
            self._fail(st, "range with a step")
        var = st.target.id
        self._declare(var, INT, st)
        self.types[var] = INT
        v = _c_name(var)
        self._emit(depth, f"for ({v} = {_strip(lo)}; {v} < {_strip(hi)}; ++{v}) {{")
        self._stmts(st.body, depth + 1)
        self._emit(depth, "}")

    def _declare(self, name, t, node):
        if name in self.consts or name in self.arg_names and name not in self.types:
            self._fail(node, f"rebinding the constant {name!r}")
        if name in self.arg_names:
            if self.types[name] != t and not (self.types[name] == REAL and t == INT):
                self._fail(node, f"changing the type of argument {name!r}")
            return
        old = self.locals.get(name)
        if old is None:
            self.locals[name] = t
        elif old != t and not (old == REAL and t == INT):
            if old == INT and t == REAL:
                self.locals[name] = REAL
            else:
                self._fail(node, f"changing the type of {name!r}")

    def _target(self, target, value_type, node) -> str:
        if isinstance(target, ast.Name):
            if value_type is not None:
                self._declare(target.id, value_type, node)
                self.types[target.id] = self.locals.get(target.id, value_type)
            return _c_name(target.id)
        if isinstance(target, ast.Subscript):
            if isinstance(target.value, ast.Name):
                self.written.add(target.value.id)
            base = self._expr(target.value)
            index = self._expr(target.slice)
            return f"{base.code}[{_strip(index.code)}]"
        self._fail(node, "this assignment target")

    def _assign(self, target, value, depth, node):
        # a, b = f(...) / a, b = array / a, b = x, y
        if isinstance(target, ast.Tuple):
            names = target.elts
            if isinstance(value, ast.Tuple):
                vals = [self._expr(v) for v in value.elts]
                tmp = []
                for i, v in enumerate(vals):  # all from the pre-assignment values
                    t = f"tup{len(self.locals)}_{i}"
                    self._declare(t, v.type, node)
                    self._emit(depth, f"{t} = {_strip(v.code)};")
                    tmp.append((t, v.type))
                for n, (t, ty) in zip(names, tmp):
                    self._emit(depth, f"{self._target(n, ty, node)} = {t};")
                return
            if isinstance(value, ast.Call) and self._core_callee(value) is not None:
                fn, args = self._call_args(value)
                outs = []
                for n, ty in zip(names, fn.returns):
                    if _is_array(ty):
                        self._declare(n.id, ty, node)
                        self.types[n.id] = ty
                        outs.append(_c_name(n.id))
                    else:
                        outs.append("&" + self._target(n, ty, node))
                return self._emit(depth, f"{fn.name}({', '.join(args + outs)});")
            src = self._expr(value)
            if _is_array(src.type):
                for i, n in enumerate(names):
                    self._emit(depth, f"{self._target(n, REAL, node)} = {src.code}[{i}];")
                return
            self._fail(node, "this tuple assignment")
        # x = [0.0] * n
        if (
            isinstance(value, ast.BinOp)
            and isinstance(value.op, ast.Mult)
            and isinstance(value.left, ast.List)
            and len(value.left.elts) == 1
        ):
            fill = self._expr(value.left.elts[0])
            count = self._expr(value.right)
            if not count.is_const:
                self._fail(node, "a list of a length not known when printing")
            name = target.id
            self._declare(name, array_of(count.const), node)
            self.types[name] = array_of(count.const)
            for i in range(int(count.const)):
                self._emit(depth, f"{_c_name(name)}[{i}] = {fill.code};")
            return
        v = self._expr(value)
        if _is_array(v.type):
            self._fail(node, "assigning an array")
        tgt = self._target(target, v.type, node)
        self._emit(depth, f"{tgt} = {_strip(v.code)};")

    def _return(self, st, depth):
        value = st.value
        if isinstance(value, ast.Call) and self._core_callee(value) is not None:
            fn, args = self._call_args(value)
            self._set_returns(fn.returns, st)
            outs = [f"bzc_r{i}" for i in range(len(fn.returns))]
            if self.single:
                self._emit(depth, f"return {fn.name}({', '.join(args)});")
            else:
                self._emit(depth, f"{fn.name}({', '.join(args + outs)});")
                self._emit(depth, "return;")
            return
        if isinstance(value, ast.Tuple):
            vals = [self._expr(v) for v in value.elts]
            self._set_returns([v.type for v in vals], st)
            for i, v in enumerate(vals):
                if _is_array(v.type):
                    for j in range(v.type[1]):
                        self._emit(depth, f"bzc_r{i}[{j}] = {v.code}[{j}];")
                else:
                    self._emit(depth, f"*bzc_r{i} = {_strip(v.code)};")
            return self._emit(depth, "return;")
        v = self._expr(value)
        self._set_returns([v.type], st, single=True)
        self._emit(depth, f"return {_strip(v.code)};")

    def _set_returns(self, types, node, single=False):
        types = list(types)
        if self.returns and (len(types) != len(self.returns) or single != self.single):
            self._fail(node, "returns of different shapes")
        if not self.returns:
            self.returns, self.single = types, single
        else:  # widen int -> real across returns
            self.returns = [REAL if REAL in (a, b) else a for a, b in zip(self.returns, types)]

    # ---- expressions --------------------------------------------------------------------
    def _const(self, value) -> _Value:
        if isinstance(value, np.generic):  # an entry of a constant array
            value = value.item()
        if isinstance(value, (bool, int, float)) and not isinstance(value, complex):
            t = INT if isinstance(value, (bool, int)) else REAL
            return _Value(self.p.literal(value), t, value, True)
        return _Value("", None, value, True)  # a tuple or a NamedTuple: folded on use

    def _expr(self, node) -> _Value:
        if isinstance(node, ast.Constant):
            if not isinstance(node.value, (int, float)):
                self._fail(node, f"the constant {node.value!r}")
            return self._const(node.value)
        if isinstance(node, ast.Name):
            name = node.id
            if name in self.types:
                return _Value(_c_name(name), self.types[name])
            if name in self.consts:
                return self._const(self.consts[name])
            if name in self.globals and isinstance(self.globals[name], (int, float)):
                return self._const(self.globals[name])
            self._fail(node, f"the name {name!r}")
        if isinstance(node, ast.Attribute):
            base = self._expr(node.value)
            if not base.is_const:
                self._fail(node, "an attribute of a runtime value")
            return self._const(getattr(base.const, node.attr))
        if isinstance(node, ast.Subscript):
            base = self._expr(node.value)
            index = self._expr(node.slice)
            if base.is_const:
                if index.is_const:
                    return self._const(base.const[index.const])
                table, t = self._table(base.const)
                return _Value(f"{table}[{_strip(index.code)}]", t)
            if not _is_array(base.type):
                self._fail(node, "indexing a scalar")
            return _Value(f"{base.code}[{_strip(index.code)}]", REAL)
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                self._fail(node, f"the operator {type(node.op).__name__}")
            a, b = self._expr(node.left), self._expr(node.right)
            if op == "/" and a.type == INT and b.type == INT:
                return _Value(f"(({self.p.real}){a.code} / {b.code})", REAL)
            t = INT if a.type == INT and b.type == INT else REAL
            return _Value(f"({a.code} {op} {b.code})", t)
        if isinstance(node, ast.UnaryOp):
            a = self._expr(node.operand)
            if isinstance(node.op, ast.USub):
                if a.is_const:
                    return self._const(-a.const)
                return _Value(f"(-{a.code})", a.type)
            if isinstance(node.op, ast.Not):
                if a.is_const:
                    return self._const(not a.const)
                return _Value(f"(!{a.code})", INT)
            self._fail(node, "this unary operator")
        if isinstance(node, ast.BoolOp):
            vals = [self._expr(v) for v in node.values]
            conj = isinstance(node.op, ast.And)
            # A constant term decides the whole (False in an and, True in an or) or drops out.
            if any(v.is_const and bool(v.const) != conj for v in vals):
                return self._const(not conj)
            vals = [v for v in vals if not v.is_const]
            if not vals:
                return self._const(conj)
            if len(vals) == 1:
                return _Value(f"({vals[0].code} != 0)", INT)
            op = " && " if conj else " || "
            return _Value("(" + op.join(v.code for v in vals) + ")", INT)
        if isinstance(node, ast.Compare):
            parts = []
            left = self._expr(node.left)
            for op, right_node in zip(node.ops, node.comparators):
                right = self._expr(right_node)
                sym = _CMPOPS.get(type(op))
                if sym is None:
                    self._fail(node, f"the comparison {type(op).__name__}")
                parts.append(f"({left.code} {sym} {right.code})")
                left = right
            return _Value(parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")", INT)
        if isinstance(node, ast.IfExp):
            test = self._expr(node.test)
            a, b = self._expr(node.body), self._expr(node.orelse)
            if test.is_const:
                return a if test.const else b
            t = INT if a.type == INT and b.type == INT else REAL
            return _Value(f"({_strip(test.code)} ? {a.code} : {b.code})", t)
        if isinstance(node, ast.Call):
            return self._call(node)
        self._fail(node, type(node).__name__)

    def _table(self, values) -> tuple:
        """A constant tuple or array indexed at run time: a local static table, of ints when
        every entry is an integer (indices, flags), else of reals; (name, entry type)."""
        name = f"table{len(self.tables)}"
        size = max(len(values), 1)
        if len(values) and all(isinstance(v, (bool, int, np.integer, np.bool_)) for v in values):
            items = ", ".join(str(int(v)) for v in values)
            self.tables.append(f"    static const int {name}[{size}] = {{{items}}};\n")
            return name, INT
        items = ", ".join(self.p.literal(float(v)) for v in values) or self.p.literal(0.0)
        self.tables.append(f"    static const {self.p.real} {name}[{size}] = {{{items}}};\n")
        return name, REAL

    def _core_callee(self, node):
        if isinstance(node.func, ast.Name):
            target = self.globals.get(node.func.id)
            if inspect.isfunction(target) and node.func.id not in _BUILTINS:
                return target
        return None

    def _call_args(self, node):
        callee = self._core_callee(node)
        sig = [p for p in inspect.signature(callee).parameters]
        constants, params, args = {}, {}, []
        for name, a in zip(sig, node.args):
            v = self._expr(a)
            if v.is_const:
                constants[name] = v.const
            else:
                params[name] = v.type
                args.append(_strip(v.code))
        fn = self.p.function(callee, constants, params)
        return fn, args

    def _call(self, node) -> _Value:
        if not isinstance(node.func, ast.Name) or node.keywords:
            self._fail(node, "this call")
        name = node.func.id
        if name == "len":
            v = self._expr(node.args[0])
            if v.is_const:
                return self._const(len(v.const))
            if _is_array(v.type):
                return self._const(v.type[1])
            self._fail(node, "len of a scalar")
        args = [self._expr(a) for a in node.args]
        if name in ("sin", "cos", "sqrt", "atan2"):
            return _Value(f"{self.p._math(name)}({', '.join(_strip(a.code) for a in args)})", REAL)
        if name == "abs":
            return _Value(f"{self.p._math('fabs')}({_strip(args[0].code)})", REAL)
        if name in ("fmin", "fmax"):
            # Python's min/max, as the compiled kernel binds them: the first unless the second
            # is smaller (larger); no libm.
            return _Value(f"{self.p.prefix}{name}({args[0].code}, {args[1].code})", REAL)
        if name == "where_greater":
            a, b, x, y = args
            return _Value(f"(({a.code} > {b.code}) ? {x.code} : {y.code})", REAL)
        callee = self._core_callee(node)
        if callee is not None:
            fn, cargs = self._call_args(node)
            if not fn.single:
                self._fail(node, "a call returning a tuple inside an expression")
            return _Value(f"{fn.name}({', '.join(cargs)})", fn.returns[0])
        self._fail(node, f"the function {name!r}")


_BUILTINS = {"len", "abs", "range", "sin", "cos", "sqrt", "atan2", "fmin", "fmax", "where_greater"}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


def _strip(code: str) -> str:
    """Drop one pair of outer parentheses when they enclose the whole expression."""
    if code.startswith("(") and code.endswith(")"):
        depth = 0
        for i, ch in enumerate(code):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and i < len(code) - 1:
                return code
        return code[1:-1]
    return code
