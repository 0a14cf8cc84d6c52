"""Every registered solver honours the Solver contract, and the registry, the entry points and
the public exports agree."""

import dataclasses
import inspect

import pytest

import cosim
from cosim.registry import get_solver_class, solver_entry_points
from cosim.solver import Estimate, Geometry, Solver

NAMES = sorted(solver_entry_points())


def test_the_shipped_plugins_are_registered():
    assert {"ode", "bem", "mps", "fnbem"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_plugin_implements_the_contract_with_the_same_signatures(name):
    cls = get_solver_class(name)
    assert issubclass(cls, Solver)
    assert not inspect.isabstract(cls), f"{cls} leaves abstract methods unimplemented"
    assert dataclasses.is_dataclass(cls.Settings) and cls.Settings.__dataclass_params__.frozen
    for meth in ("initialize", "advance", "get_interface", "set_interface", "boundaries",
                 "save_state", "restore_state", "max_stable_dt", "finalize", "snapshot",
                 "series", "field_info"):
        base = inspect.signature(getattr(Solver, meth))
        mine = inspect.signature(getattr(cls, meth))
        assert list(mine.parameters) == list(base.parameters), (name, meth)


@pytest.mark.parametrize("name", NAMES)
def test_plugin_describes_itself_before_a_run_with_the_contracts_class_methods(name):
    # geometry and estimate (cosim check) work from the settings alone: class methods with
    # the contract's signatures, returning the contract's types or None
    cls = get_solver_class(name)
    for meth, kind in (("geometry", Geometry), ("estimate", Estimate)):
        assert isinstance(inspect.getattr_static(cls, meth), classmethod), (name, meth)
        base = inspect.signature(getattr(Solver, meth))
        mine = inspect.signature(getattr(cls, meth))
        assert list(mine.parameters) == list(base.parameters), (name, meth)
        if name != "ode":   # ode keeps the defaults (nothing to cross-check, size negligible)
            assert isinstance(getattr(cls, meth)(cls.Settings()), kind), (name, meth)
    assert Solver.geometry(None) is None and Solver.estimate(None) is None


@pytest.mark.parametrize("name", NAMES)
def test_plugin_is_exported_by_its_package(name):
    ep = solver_entry_points()[name]
    module, _, attr = ep.value.partition(":")
    mod = __import__(module, fromlist=[attr])
    assert attr in getattr(mod, "__all__", ()), f"{module}.__all__ lacks {attr}"


def test_cosim_exports_exist():
    for name in cosim.__all__:
        assert hasattr(cosim, name)
