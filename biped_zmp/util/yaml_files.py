"""The one YAML reader of the package: scenario files, design configs and schedules.

:class:`YamlLoader` is PyYAML's safe loader with the YAML 1.2 core schema's floats (``5e-3``
and ``1e9`` are numbers) that refuses a key given twice in one mapping, naming both lines.
:func:`load_yaml` reads a file with it, and every error it raises (missing file, bytes that
are not UTF-8, bad syntax, duplicate key) is one ``ValueError`` line that starts with the file.
:mod:`biped_zmp.util.yaml_typed` loads the same text into a dataclass schema with Drake's
``yaml_load_typed`` (this module needs no Drake).
"""

import re
from pathlib import Path

import yaml

__all__ = [
    "YamlLoader",
    "DuplicateKeyError",
    "read_text",
    "parse_yaml",
    "load_yaml",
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
