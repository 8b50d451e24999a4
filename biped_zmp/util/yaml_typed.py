"""A YAML file loaded into a dataclass schema: :class:`~biped_zmp.util.yaml_files.YamlLoader`
for the syntax, duplicate keys and YAML 1.2 numbers, a walk of the field names and types
against the schema for one-line messages, then Drake's ``yaml_load_typed`` for the object.
"""

import dataclasses
import types
import typing

from pydrake.common.yaml import yaml_load_typed

from biped_zmp.util.validation import fail, is_number
from biped_zmp.util.yaml_files import parse_yaml, read_text

__all__ = ["load_typed", "check_yaml_types", "type_name"]


#: What ``typing.get_origin`` returns for ``X | None`` (and for ``typing.Optional[X]``).
_UNIONS = (types.UnionType, typing.Union)


def type_name(tp) -> str:
    """A reader's name for a schema type: ``a number``, ``a list of a number``..."""
    origin = typing.get_origin(tp)
    if origin in _UNIONS:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return f"{type_name(args[0])} or null"
    if origin is list:
        return f"a list of {type_name(typing.get_args(tp)[0])}"
    if dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        tp, str(tp)
    )


def check_yaml_types(value, tp, path: str) -> None:
    """Walk untyped YAML against a dataclass schema: an unknown key or a wrong type is a
    ValueError naming the field (``yaml_load_typed``'s own messages do not)."""
    origin = typing.get_origin(tp)
    if origin in _UNIONS:
        if value is None:
            return
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        check_yaml_types(value, args[0], path)
        return
    if origin is list:
        if not isinstance(value, list):
            fail(path, type_name(tp), value)
        (item,) = typing.get_args(tp)
        for i, v in enumerate(value):
            check_yaml_types(v, item, f"{path}[{i}]")
        return
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail(path, type_name(tp), value)
        hints = typing.get_type_hints(tp)
        # A field with metadata {"yaml": False} is for the Python API only.
        names = [f.name for f in dataclasses.fields(tp) if f.metadata.get("yaml", True)]
        for key, v in value.items():
            if key not in names:
                raise ValueError(
                    f"{path}.{key}: unknown field; allowed fields of {tp.__name__}: {sorted(names)}"
                )
            check_yaml_types(v, hints[key], f"{path}.{key}")
        return
    if tp is float:
        if not is_number(value):
            fail(path, "a number", value)
    elif tp is int:
        if not (isinstance(value, int) and not isinstance(value, bool)):
            fail(path, "an integer", value)
    elif tp is bool:
        if not isinstance(value, bool):
            fail(path, "true or false", value)
    elif tp is str:
        if not isinstance(value, str):
            fail(path, "a string", value)


def load_typed(path, schema, what: str = "file", *, raw=None, text=None):
    """The YAML file ``path`` loaded into the dataclass ``schema`` by ``yaml_load_typed``.

    The text is read once. :class:`YamlLoader` parses it first (duplicate keys, syntax), the
    field names and types are checked against ``schema`` (:func:`check_yaml_types`), and
    ``yaml_load_typed`` then builds the typed object from the same text (YAML 1.2 floats
    such as ``5e-3`` reach it as strings, which it converts for a float field).  Range
    checks are the dataclasses' own ``validate`` methods, run by the caller.  ``raw`` and
    ``text``: the already parsed content and text of ``path`` (to pick the schema first).
    """
    label = str(path)
    if text is None:
        text = read_text(path, what)
    if raw is None:
        raw = parse_yaml(text, label)
    if not isinstance(raw, dict):
        raise ValueError(f"{label}: the top level must be a mapping ({type_name(schema)})")
    # Drake drops root keys that start with "_" (anchors and templates): so do the checks.
    check_yaml_types({k: v for k, v in raw.items() if not str(k).startswith("_")}, schema, label)
    try:
        return yaml_load_typed(schema=schema, data=text)
    except (RuntimeError, ValueError, AssertionError, TypeError) as error:
        raise ValueError(f"{label}: {' '.join(str(error).split())}") from None
