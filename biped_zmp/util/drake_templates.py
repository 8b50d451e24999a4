"""Templated LeafSystems defined without pydrake's call-stack walks.

``TemplateSystem.define`` without ``scope`` finds its module by ``inspect.stack()``, and each
instantiation's ``ToScalarType`` / ``ToScalarTypeMaybe`` template methods do so always
(``pydrake.systems.scalar_conversion``). ``inspect.stack()`` reads the source context of every
frame on the stack: about 45 ms per call during an import, 34 calls per process (1.6 CPU-s,
docs/speed.md). The module it finds is that of one frame, which ``sys._getframe`` gives
without the walk.
"""

from __future__ import annotations

import inspect
import sys

from pydrake.common import cpp_template
from pydrake.systems.scalar_conversion import TemplateSystem

__all__ = ["template_system"]

#: pydrake's own lookup, kept for the check that the frame's lookup finds the same module
#: (None if a pydrake release no longer has it: its templates then keep their own lookup).
PYDRAKE_MODULE_LOOKUP = getattr(cpp_template, "_get_module_from_stack", None)


def _module_of_frame(frame: int = 2):
    # pydrake's cpp_template._get_module_from_stack: inspect.getmodule(inspect.stack()[frame][0]),
    # whose frame 0 is the function itself; sys._getframe(frame) is that frame.
    return inspect.getmodule(sys._getframe(frame))


def template_system(name: str, module_name: str):
    """``TemplateSystem.define(name, scope=<module module_name>)``, with pydrake's module lookup
    for the template methods of each instantiation taken from the frame, not the whole stack
    (the same module)."""
    if PYDRAKE_MODULE_LOOKUP is not None:
        cpp_template._get_module_from_stack = _module_of_frame
    return TemplateSystem.define(name, scope=sys.modules[module_name])
