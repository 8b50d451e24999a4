"""The templated systems' module lookup is pydrake's, without its stack walk."""

import sys

import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common import cpp_template

from biped_zmp.model.plant import BipedPlant_
from biped_zmp.util.drake_templates import PYDRAKE_MODULE_LOOKUP, _module_of_frame


def _inner(lookup, frame):
    return lookup(frame)


def _outer(lookup, frame):
    return _inner(lookup, frame)


@pytest.mark.parametrize("frame", [1, 2, 3, 4])
def test_the_frame_lookup_finds_the_module_pydrakes_stack_walk_finds(frame):
    # Frames 1-3 are _inner, _outer and this test (this module), 4 pytest's caller of it.
    expected = _outer(PYDRAKE_MODULE_LOOKUP, frame)
    assert _outer(_module_of_frame, frame) is expected
    assert (expected is sys.modules[__name__]) == (frame < 4)


def test_the_templates_convert_with_the_frame_lookup():
    assert cpp_template._get_module_from_stack is _module_of_frame
    plant = BipedPlant_[float]()
    converted = plant.ToAutoDiffXd()
    assert isinstance(converted, BipedPlant_[AutoDiffXd])
    # The template methods keep the module pydrake's walk gives them.
    scope = BipedPlant_[float].ToScalarType._scope
    assert scope is sys.modules["pydrake.systems.scalar_conversion"]
