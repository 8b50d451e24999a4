"""A generated cross-check of the plant: the LeafSystem's ToSymbolic() derivatives, through
pydrake.symbolic.to_sympy and sympy.cse, printed as Python (floats with repr: sympy's own
printers keep 15 digits) and run on floats, reproduce the float LeafSystem and the kernel's
compiled core at random states and inputs to 1e-11.  A test only: the generated code is not
used anywhere else."""

import dataclasses
import math

import numpy as np
import pytest

sympy = pytest.importorskip("sympy")
pytest.importorskip("numba")

from pydrake.symbolic import Expression, MakeVectorVariable, to_sympy  # noqa: E402
from sympy.printing.pycode import PythonCodePrinter  # noqa: E402

from biped_zmp.model.params import PrototypeParams  # noqa: E402
from biped_zmp.model.plant import BipedPlant, plant_constants  # noqa: E402
from biped_zmp.model.smart import SmartLinkage  # noqa: E402
from biped_zmp.simulation import kernel  # noqa: E402

INPUTS = (("x", 8), ("u", 2), ("p", 3), ("l", 4))


class _ReprFloats(PythonCodePrinter):
    def _print_Float(self, expr):
        # Every bit of the double: Drake's constants are doubles, repr round-trips them.
        return repr(float(expr))


def _prototype():
    # Backlash on both joints, so that the dead zone's branches are in the expressions.
    p = PrototypeParams()
    return dataclasses.replace(
        p,
        ankle_compliance=dataclasses.replace(p.ankle_compliance, backlash_rad=1e-3),
        trunk_compliance=dataclasses.replace(p.trunk_compliance, backlash_rad=2e-3),
    )


def _generated_derivatives(plant):
    """The plant's derivatives as a Python function of (x, u, p, l), generated from its
    symbolic form."""
    sym = plant.ToSymbolic()
    ctx = sym.CreateDefaultContext()
    variables = {name: MakeVectorVariable(n, name) for name, n in INPUTS}
    ctx.SetContinuousState([Expression(v) for v in variables["x"]])
    for port, (name, _) in enumerate(INPUTS[1:]):
        sym.get_input_port(port).FixValue(ctx, [Expression(v) for v in variables[name]])
    xdot = sym.EvalTimeDerivatives(ctx).CopyToVector()
    memo = {}
    exprs = [to_sympy(e, memo=memo) for e in xdot]
    # Plain names for the Drake variables (sympy's Dummy names are not identifiers).
    by_id = {v.get_id(): f"{name}_{i}" for name, vs in variables.items() for i, v in enumerate(vs)}
    rename = {}
    for s in set().union(*(e.free_symbols for e in exprs)):
        rename[s] = sympy.Symbol(by_id[memo[s].get_id()])
    exprs = [e.xreplace(rename) for e in exprs]
    common, reduced = sympy.cse(exprs)
    printer = _ReprFloats({"fully_qualified_modules": True})
    lines = ["def derivatives(x, u, p, l):"]
    for name, n in INPUTS:
        lines.append(f"    {', '.join(f'{name}_{i}' for i in range(n))}, = {name}")
    lines += [f"    {printer.doprint(s)} = {printer.doprint(v)}" for s, v in common]
    lines.append(f"    return [{', '.join(printer.doprint(e) for e in reduced)}]")
    namespace = {"math": math}
    exec(compile("\n".join(lines), "<generated plant>", "exec"), namespace)  # noqa: S102
    return namespace["derivatives"], len(common)


def test_generated_plant_reproduces_the_leaf_system_and_the_kernel():
    params = _prototype()
    plant = BipedPlant(params)
    generated, n_common = _generated_derivatives(plant)
    assert n_common > 20  # cse found the shared SMART and mass-matrix terms
    ctx = plant.CreateDefaultContext()
    x_rest = ctx.get_continuous_state_vector().CopyToVector()
    P = plant_constants(params)
    linkages = (SmartLinkage(params.ankle_smart), SmartLinkage(params.trunk_smart))
    half = (0.5e-3, 1e-3)  # half the free play of each joint
    rng = np.random.default_rng(3)
    branches = set()
    for _ in range(200):
        x = x_rest.copy()
        x[:2] += rng.uniform(-60.0, 60.0, 2)  # motor angles about the centres
        # Link angles within three times the free play of the SMART's joint angle: the dead
        # zone's inside and outside.
        offset = rng.uniform(-3.0, 3.0, 2) * half
        for j in (0, 1):
            x[2 + j] = linkages[j].joint_angle(x[j]) + offset[j]
            branches.add((j, bool(abs(offset[j]) < half[j])))
        x[4:6] = rng.uniform(-200.0, 200.0, 2)
        x[6:8] = rng.uniform(-2.0, 2.0, 2)
        u = rng.uniform(-12.0, 12.0, 2)
        p = (rng.uniform(-0.1, 0.1), rng.uniform(-1.0, 1.0), rng.uniform(-20.0, 20.0))
        loads = (rng.uniform(0.0, 2.0), rng.uniform(-0.08, 0.08), 0.0, 0.0)
        ctx.SetContinuousState(x)
        for port, value in enumerate((u, p, loads)):
            plant.get_input_port(port).FixValue(ctx, np.asarray(value, dtype=float))
        want = plant.EvalTimeDerivatives(ctx).CopyToVector()
        got = np.array(generated(x, u, p, loads))
        scale = np.maximum(1.0, np.abs(want))
        np.testing.assert_array_less(np.abs(got - want), 1e-11 * scale)
        compiled = kernel.NUMBA_CORE.prototype(P, x, (u[0], u[1]), p, loads, True)
        np.testing.assert_array_less(np.abs(np.array(compiled[:8]) - want), 1e-11 * scale)
    assert len(branches) == 4  # both sides of each joint's free play were seen
