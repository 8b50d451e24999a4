"""The one YAML reader of the package: scenario files, design configs and schedules.

:class:`YamlLoader` is PyYAML's safe loader with the YAML 1.2 core schema's floats (``5e-3``
and ``1e9`` are numbers) that refuses a key given twice in one mapping, naming both lines.
:func:`load_yaml` reads a file with it, and every error it raises (missing file, bytes that
are not UTF-8, bad syntax, duplicate key) is one ``ValueError`` line that starts with the file.
:func:`load_typed` then loads the same text into a dataclass schema with Drake's
``yaml_load_typed`` after checking the field names and types against the schema.
"""

import dataclasses
import re
import types
import typing
from pathlib import Path

import yaml

from biped_zmp.util.validation import fail, is_number

__all__ = [
    "YamlLoader",
    "DuplicateKeyError",
    "read_text",
    "parse_yaml",
    "load_yaml",
    "load_typed",
    "check_yaml_types",
    "type_name",
]


class DuplicateKeyError(ValueError):
    """A mapping gives the same key twice (PyYAML would keep the last silently)."""


#: The YAML 1.2 core schema's float (https://yaml.org/spec/1.2.2/#1023-core-schema), plus
#: PyYAML's digit separators: unlike YAML 1.1 it needs neither a dot nor a signed exponent.
_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                       |\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
                       |[0-9][0-9_]*[eE][-+]?[0-9]+)
                       |[-+]?\.(?:inf|Inf|INF)
                       |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class YamlLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2 floats that refuses duplicate keys."""

    def construct_mapping(self, node, deep=False):
        # Checked on the node's own keys, before merge keys (<<) are flattened in: a key
        # that overrides a merged one is not a duplicate.
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(
                    key_node, yaml.ScalarNode
                ):
                    continue
                key = key_node.value
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise DuplicateKeyError(
                        f"key {key!r} is given twice in one mapping, at line {seen[key]} and "
                        f"at line {line} (keep one)"
                    )
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


# The float rule replaced in place (its first characters, "-+.0123456789", are the same).
YamlLoader.yaml_implicit_resolvers = {
    first: [
        (tag, _FLOAT_12 if tag == "tag:yaml.org,2002:float" else regexp)
        for tag, regexp in resolvers
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def read_text(path, what: str = "file") -> str:
    """The text of ``path`` (UTF-8); every failure is one ``ValueError`` naming the file.

    ``what`` names the file's role in the messages (``"scenario file"``).
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory, not a file")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {error.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(
            f"{what} {str(path)!r} is not UTF-8 text (byte 0x{data[error.start]:02x} at "
            f"offset {error.start}; a binary file?)"
        ) from None


def parse_yaml(text: str, label: str):
    """``text`` parsed by :class:`YamlLoader`; errors are one line starting with ``label``."""
    try:
        return yaml.load(text, Loader=YamlLoader)  # noqa: S506 -- a SafeLoader
    except DuplicateKeyError as error:
        raise DuplicateKeyError(f"{label}: {error}") from None
    except yaml.YAMLError as error:
        raise ValueError(f"{label}: not valid YAML: {' '.join(str(error).split())}") from None


def load_yaml(path, what: str = "file"):
    """The untyped content of the YAML file ``path`` (mappings, lists, scalars)."""
    return parse_yaml(read_text(path, what), str(path))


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
    from pydrake.common.yaml import yaml_load_typed  # Drake: only for a typed load

    try:
        return yaml_load_typed(schema=schema, data=text)
    except (RuntimeError, ValueError, AssertionError, TypeError) as error:
        raise ValueError(f"{label}: {' '.join(str(error).split())}") from None
