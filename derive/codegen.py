"""Write a derived model as a Numba module.

One deterministic common-subexpression elimination runs over the mass matrix, the forcing
vector and every output group together; each generated function then carries only the
subexpressions it needs. Functions fill preallocated arrays; the module header lists every
argument slot by name and the sha256 of the derivation sources, so a test can tell when the
generated code is stale.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import sympy as sm
from sympy.printing.pycode import PythonCodePrinter

from derive.model import Symbolics
from derive.sparse_solve import solver_source

DERIVE_DIR = Path(__file__).resolve().parent


# derive/ files that do not shape the equations (the command line, the effects' dispatcher)
_NOT_HASHED = ("__main__.py", "effects_dispatch.py")


def source_hash() -> str:
    """sha256 over the derivation's source files that shape the equations, in name order."""
    digest = hashlib.sha256()
    for path in sorted(DERIVE_DIR.glob("*.py")):
        if path.name in _NOT_HASHED:
            continue
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


class _Printer(PythonCodePrinter):
    def _print_Symbol(self, expr):  # noqa: N802 (sympy printer API)
        return expr.name

    def _print_Pow(self, expr, rational=False):  # noqa: N802
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 1 < abs(exp) <= 4:
            b = self.parenthesize(base, 100)
            prod = "*".join([b] * int(abs(exp)))
            return prod if exp > 0 else f"1.0/({prod})"
        if exp == sm.S.Half:
            return f"math.sqrt({self._print(base)})"
        return super()._print_Pow(expr, rational=rational)


def _closure(needed: set, defs: dict, order: list) -> list:
    """The cse assignments (in order) that the expressions in ``needed`` depend on."""
    keep = set()
    stack = list(needed)
    while stack:
        s = stack.pop()
        if s in keep or s not in defs:
            continue
        keep.add(s)
        stack.extend(defs[s].free_symbols)
    return [s for s in order if s in keep]


def generate(sym: Symbolics) -> str:
    n = len(sym.q)
    triu = [(i, j) for i in range(n) for j in range(i, n)]
    groups: list[tuple[str, list[tuple[str, sm.Expr]]]] = [
        ("mass_matrix", [(f"M[{i}, {j}]", sym.mass_matrix[i, j]) for i, j in triu]),
        ("forcing", [(f"F[{i}]", sym.forcing[i]) for i in range(n)]),
    ]
    udot = set(sym.udot)
    # outputs of the accelerations (prescribed torques) get their own cse, so adding them
    # leaves the equations of motion byte-identical
    extra = []
    for name, items in sym.outputs.items():
        group = (name, [(f"out[{k}]", e) for k, (_, e) in enumerate(items)])
        needs_udot = any(sm.sympify(e).free_symbols & udot for _, e in items)
        (extra if needs_udot else groups).append(group)

    defs: dict = {}
    order: list = []
    reduced_groups = []
    for part, prefix in ((groups, "x"), (extra, "y")):
        flat = [e for _, items in part for _, e in items]
        symbols = sm.numbered_symbols(prefix, real=True)
        replacements, reduced = sm.cse(flat, symbols=symbols, order="canonical")
        defs.update(replacements)
        order += [s for s, _ in replacements]
        reduced_iter = iter(reduced)
        reduced_groups += [(name, [(lhs, next(reduced_iter)) for lhs, _ in items])
                           for name, items in part]
    uses_udot = {name for name, _ in extra}

    pr = _Printer({"fully_qualified_modules": True})
    slots = {"q": sym.q, "u": sym.u, "udot": sym.udot, "r": sym.prescribed,
             "p": sym.parameters, "inputs": sym.inputs}

    def unpack(used: set) -> list[str]:
        lines = []
        for arr, syms in slots.items():
            for k, s in enumerate(syms):
                if s in used:
                    lines.append(f"    {s.name} = {arr}[{k}]")
        return lines

    def function(name, args, items, doc, mirror=False):
        exprs = [e for _, e in items]
        used_top = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
        cse_lines = _closure(used_top, defs, order)
        used = set(used_top)
        for s in cse_lines:
            used |= defs[s].free_symbols
        body = unpack(used)
        body += [f"    {s.name} = {pr.doprint(defs[s])}" for s in cse_lines]
        body += [f"    {lhs} = {pr.doprint(e)}" for lhs, e in items]
        if mirror:
            body += [f"    M[{j}, {i}] = M[{i}, {j}]" for i, j in triu if i != j]
        return [
            "",
            "",
            "@njit(cache=True, fastmath=False, error_model='numpy')",
            f"def {name}({', '.join(args)}):",
            f'    """{doc}"""',
            *body,
        ]

    lines = _header(sym)
    mm = dict(reduced_groups)
    lines += function(
        "mass_matrix_forcing", ["q", "u", "r", "p", "inputs", "M", "F"],
        mm["mass_matrix"] + mm["forcing"],
        "Fill M (n x n, symmetric) and F (n) so that M @ udot = F.", mirror=True)
    lines += solver_source(sym.mass_matrix)
    docs = {
        "contact_kinematics": "Toe and heel positions and velocities: " +
        ", ".join(lbl for lbl, _ in sym.outputs["contact_kinematics"]) + ".",
        "body_outputs": "Whole-body quantities: " +
        ", ".join(lbl for lbl, _ in sym.outputs["body_outputs"]) + ".",
        "landmarks": "Landmark positions (x, y pairs): " +
        ", ".join(lbl for lbl, _ in sym.outputs["landmarks"]) + ".",
        "joint_angles": "Joint angles in the Figure 1 convention (rad, docs/conventions.md): " +
        ", ".join(lbl for lbl, _ in sym.outputs["joint_angles"]) + ".",
        "segment_angles": "Absolute segment angles (rad, anticlockwise from +x): " +
        ", ".join(lbl for lbl, _ in sym.outputs["segment_angles"]) + ".",
        "free_foot_heights": "Heights of the free foot's toe and heel points (m): " +
        ", ".join(lbl for lbl, _ in sym.outputs["free_foot_heights"]) + ".",
        "prescribed_torques": "Torques (N m, on the joint angle: power = torque * omega) "
        "driving the prescribed joints, given the accelerations udot: " +
        ", ".join(lbl for lbl, _ in sym.outputs.get("prescribed_torques", ())) + ".",
    }
    for name in sym.outputs:
        args = ["q", "u", "udot", "r", "p", "out"] if name in uses_udot else \
            ["q", "u", "r", "p", "out"]
        lines += function(name, args, mm[name], docs[name])
    lines += ["", ""]
    return "\n".join(lines)


def _names(label: str, syms) -> list[str]:
    return [f"#   {label}[{k:2d}] {s.name}" for k, s in enumerate(syms)]


def _header(sym: Symbolics) -> list[str]:
    v = sym.variant
    out_names = {name: [lbl for lbl, _ in items] for name, items in sym.outputs.items()}
    lines = [
        f'"""Generated by `make derive` (python -m derive) for the "{v.name}" variant.',
        "",
        "DO NOT EDIT: regenerate instead.",
        f"{v.description}",
        '"""',
        "# fmt: off",
        "# ruff: noqa",
        f"# derive sources sha256: {source_hash()}",
        "#",
        "# Argument slots:",
        *_names("q", sym.q),
        *_names("u", sym.u),
        *_names("r", sym.prescribed),
        *_names("p", sym.parameters),
        *_names("inputs", sym.inputs),
        "",
        "import math",
        "",
        "from numba import njit",
        "",
        f"VARIANT = {v.name!r}",
        f"SOURCE_SHA256 = {source_hash()!r}",
        f"COORDINATES = {tuple(s.name for s in sym.q)!r}",
        f"PRESCRIBED = {tuple(s.name for s in sym.prescribed)!r}",
        f"PARAMETERS = {tuple(s.name for s in sym.parameters)!r}",
        f"INPUTS = {tuple(s.name for s in sym.inputs)!r}",
        f"FREE_JOINTS = {v.free_joints!r}",
        f"PRESCRIBED_JOINTS = {v.prescribed_joints!r}",
        f"WOBBLING_SEGMENTS = {v.wobbling_segments!r}",
    ]
    for name, labels in out_names.items():
        lines.append(f"{name.upper()} = {tuple(labels)!r}")
    return lines
