"""ROS 2 message definitions for bag schemas, read from the installed interface packages.

A rosbag2 (Jazzy) MCAP file stores, for every message type, a schema with encoding
``ros2msg`` whose text is the type's ``.msg`` file followed by the ``.msg`` text of every
type it depends on (transitively), each preceded by a line of 80 ``=`` characters and a line
``MSG: pkg/Name``. This module rebuilds that text exactly the way rosbag2's
``LocalMessageDefinitionSource`` does (rosbag2_cpp, Jazzy):

* the root text is the ``.msg`` file content, unchanged (comments included);
* the dependencies of a type are the set of its non-builtin field types, visited in sorted
  order (rosbag2 keeps them in a ``std::set<std::string>``), depth-first;
* every dependency is written once (the first time it is met) as
  ``"\\n" + "=" * 80 + "\\n" + "MSG: pkg/Name\\n" + <its text and its own dependencies>``.

The RIHS01 type hash is read from the ``share/<pkg>/msg/<Name>.json`` file that rosidl
installs next to the ``.msg`` (field ``type_hashes``).

Package share directories are found through the ament index. If ``AMENT_PREFIX_PATH`` is not
set, it is defaulted to the running interpreter's prefix (``sys.prefix``), which is where the
pip-installed ROS 2 wheels put their ``share/`` tree.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "BUILTIN_TYPES",
    "SCHEMA_SEPARATOR",
    "BagError",
    "FieldSpec",
    "MessageDefinition",
    "MessageDefinitionSource",
    "get_message_definition",
    "get_type_hash",
    "normalize_type_name",
    "parse_msg_fields",
]


class BagError(Exception):
    """Any problem reading or writing a bag; the message is one human-readable line."""


#: Builtin (primitive) field types of the ROS 2 ``.msg`` language.
BUILTIN_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)

#: The line separating two definitions in a ``ros2msg`` schema.
SCHEMA_SEPARATOR = "=" * 80

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_NAME_RE = re.compile(rf"^({_NAME})(?:/(msg))?/({_NAME})$")
_FIELD_TYPE_RE = re.compile(
    rf"^(?P<base>{_NAME}(?:/{_NAME}){{0,2}})"
    r"(?P<strbound><=\d+)?"
    r"(?P<array>\[(?P<arrbound><=)?(?P<size>\d*)\])?$"
)
_FIELD_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
# Nesting deeper than this means a malformed (cyclic) set of definitions.
_MAX_DEPTH = 50


def normalize_type_name(type_name: str) -> tuple[str, str]:
    """Split a message type name into ``(package, Name)``.

    Accepts ``pkg/msg/Name`` (the form used in bags) and ``pkg/Name`` (the form used in
    ``.msg`` files and in the schema ``MSG:`` lines).

    Raises:
        BagError: the name has neither form (services, actions and IDL paths are refused).
    """
    match = _TYPE_NAME_RE.match(type_name.strip()) if isinstance(type_name, str) else None
    if match is None:
        raise BagError(
            f"unknown message type {type_name!r}: expected 'pkg/msg/Name' (or 'pkg/Name')"
        )
    return match.group(1), match.group(3)


@dataclass(frozen=True)
class FieldSpec:
    """One field or constant line of a ``.msg`` file.

    Attributes:
        type_name: builtin type (``float64``, ``string`` ...) or ``pkg/Name`` of a message.
        name: field or constant name.
        is_array: ``True`` for ``T[N]``, ``T[]`` and ``T[<=N]``.
        array_size: ``N`` of a fixed (``T[N]``) or bounded (``T[<=N]``) array, else ``None``.
        is_bounded: ``True`` for a bounded sequence ``T[<=N]``.
        string_bound: ``N`` of ``string<=N`` / ``wstring<=N``, else ``None``.
        is_constant: ``True`` for a constant (``int8 FOO=1``).
        value: the text of the constant value or default value ('' if none).
    """

    type_name: str
    name: str
    is_array: bool = False
    array_size: int | None = None
    is_bounded: bool = False
    string_bound: int | None = None
    is_constant: bool = False
    value: str = ""

    @property
    def is_builtin(self) -> bool:
        """Whether the field type is a builtin (primitive or string) type."""
        return self.type_name in BUILTIN_TYPES


def _strip_comment(line: str) -> str:
    """Remove a ``#`` comment that is not inside a quoted string value."""
    quote = ""
    for index, char in enumerate(line):
        if quote:
            if char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char == "#":
            return line[:index]
    return line


def _resolve_type(base: str, package: str) -> str:
    """Turn a field type as written in ``package``'s ``.msg`` into a builtin or ``pkg/Name``."""
    if base in BUILTIN_TYPES:
        return base
    parts = base.split("/")
    if len(parts) == 1:
        # ``Header`` is the one type that rosidl resolves outside the current package.
        return "std_msgs/Header" if base == "Header" else f"{package}/{base}"
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    if len(parts) == 2:
        return base
    raise BagError(f"unknown message type {base!r}: expected 'pkg/Name' in a .msg field")


def parse_msg_fields(text: str, package: str, *, source: str = "<msg>") -> list[FieldSpec]:
    """Parse the field and constant lines of a ``.msg`` definition.

    Handles comments, fixed arrays ``T[N]``, unbounded ``T[]`` and bounded ``T[<=N]``
    sequences, bounded strings ``string<=N``, constants ``int8 FOO=1``, default values,
    builtin types, message types with or without a package prefix (``Point`` in
    geometry_msgs means ``geometry_msgs/Point``) and ``Header`` (``std_msgs/Header``).

    Args:
        text: the ``.msg`` file content.
        package: the package the definition belongs to (for unprefixed type names).
        source: a name for the definition, used in error messages.

    Raises:
        BagError: a line cannot be parsed.
    """
    fields: list[FieldSpec] = []
    for lineno, raw_line in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw_line).strip()
        if not line:
            continue
        parts = line.split(None, 1)
        match = _FIELD_TYPE_RE.match(parts[0])
        if match is None or len(parts) < 2:
            raise BagError(f"cannot parse line {lineno} of {source}: {raw_line.strip()!r}")
        rest = parts[1].strip()
        is_constant = False
        value = ""
        if "=" in rest and _FIELD_NAME_RE.match(rest.split("=", 1)[0].strip()):
            name, value = (item.strip() for item in rest.split("=", 1))
            is_constant = True
        else:
            name_and_default = rest.split(None, 1)
            name = name_and_default[0]
            value = name_and_default[1].strip() if len(name_and_default) > 1 else ""
        if not _FIELD_NAME_RE.match(name):
            raise BagError(f"cannot parse line {lineno} of {source}: {raw_line.strip()!r}")
        type_name = _resolve_type(match.group("base"), package)
        if is_constant and type_name not in BUILTIN_TYPES:
            raise BagError(
                f"cannot parse line {lineno} of {source}: constant of non-builtin type "
                f"{type_name!r}"
            )
        string_bound = match.group("strbound")
        if string_bound and type_name not in ("string", "wstring"):
            raise BagError(f"cannot parse line {lineno} of {source}: '<=' bound on non-string type")
        size = match.group("size")
        fields.append(
            FieldSpec(
                type_name=type_name,
                name=name,
                is_array=match.group("array") is not None,
                array_size=int(size) if size else None,
                is_bounded=bool(match.group("arrbound")),
                string_bound=int(string_bound[2:]) if string_bound else None,
                is_constant=is_constant,
                value=value,
            )
        )
    return fields


@dataclass(frozen=True)
class MessageDefinition:
    """Everything a bag needs to know about one message type.

    Attributes:
        type_name: ``pkg/msg/Name``.
        encoding: schema encoding, always ``ros2msg``.
        text: the full schema text (the type's ``.msg`` then its dependencies).
        type_hash: ``RIHS01_<sha256 hex>``, or '' if the package ships no type hash.
        dependencies: ``pkg/msg/Name`` of every type in ``text`` after the root, in order.
    """

    type_name: str
    encoding: str
    text: str
    type_hash: str
    dependencies: tuple[str, ...]


def _default_share_lookup(package: str) -> Path:
    """Find a package's share directory through the ament index (see module docstring)."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise BagError(f"cannot look up ROS packages: ament_index_python missing ({exc})") from None
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError, LookupError):
        prefix = os.environ.get("AMENT_PREFIX_PATH", "")
        raise BagError(
            f"unknown message type: package {package!r} is not in the ament index "
            f"(AMENT_PREFIX_PATH={prefix!r})"
        ) from None


class MessageDefinitionSource:
    """Builds and caches :class:`MessageDefinition` objects (one cache per instance).

    Args:
        share_lookup: ``package -> share directory``; defaults to the ament index lookup.
    """

    def __init__(self, share_lookup=None) -> None:
        self._share_lookup = share_lookup or _default_share_lookup
        self._texts: dict[str, str] = {}
        self._deps: dict[str, list[str]] = {}
        self._definitions: dict[str, MessageDefinition] = {}

    def _msg_path(self, package: str, name: str, suffix: str) -> Path:
        return Path(self._share_lookup(package)) / "msg" / f"{name}{suffix}"

    def msg_text(self, type_name: str) -> str:
        """Return the raw ``.msg`` text of ``pkg/msg/Name`` (or ``pkg/Name``).

        Raises:
            BagError: ``unknown message type ...`` if the package or file does not exist.
        """
        package, name = normalize_type_name(type_name)
        key = f"{package}/{name}"
        if key not in self._texts:
            path = self._msg_path(package, name, ".msg")
            try:
                self._texts[key] = path.read_text(encoding="utf-8")
            except FileNotFoundError:
                raise BagError(
                    f"unknown message type {package}/msg/{name!s}: no definition {path}"
                ) from None
            except OSError as exc:
                raise BagError(f"cannot read message definition {path}: {exc}") from None
        return self._texts[key]

    def dependencies(self, type_name: str) -> list[str]:
        """Direct message-type dependencies of a type, as sorted ``pkg/Name`` strings."""
        package, name = normalize_type_name(type_name)
        key = f"{package}/{name}"
        if key not in self._deps:
            fields = parse_msg_fields(
                self.msg_text(key), package, source=f"{package}/msg/{name}.msg"
            )
            self._deps[key] = sorted({f.type_name for f in fields if not f.is_builtin})
        return self._deps[key]

    def type_hash(self, type_name: str) -> str:
        """Return the ``RIHS01_...`` hash of a type, or '' if the package ships none."""
        package, name = normalize_type_name(type_name)
        path = self._msg_path(package, name, ".json")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return ""
        except (OSError, ValueError) as exc:
            raise BagError(f"cannot read type hash file {path}: {exc}") from None
        full_name = f"{package}/msg/{name}"
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == full_name:
                return str(entry.get("hash_string", ""))
        return ""

    def get(self, type_name: str) -> MessageDefinition:
        """Return the :class:`MessageDefinition` of ``pkg/msg/Name``.

        Raises:
            BagError: the type or one of its dependencies is unknown or unparsable.
        """
        package, name = normalize_type_name(type_name)
        full_name = f"{package}/msg/{name}"
        if full_name in self._definitions:
            return self._definitions[full_name]
        seen: set[str] = set()
        order: list[str] = []

        def append_recursive(key: str, depth: int) -> str:
            if depth <= 0:
                raise BagError(f"message definition of {full_name} nests too deeply (cycle?)")
            text = self.msg_text(key)
            for dep in self.dependencies(key):
                if dep not in seen:
                    seen.add(dep)
                    dep_package, dep_name = normalize_type_name(dep)
                    order.append(f"{dep_package}/msg/{dep_name}")
                    text += f"\n{SCHEMA_SEPARATOR}\nMSG: {dep}\n"
                    text += append_recursive(dep, depth - 1)
            return text

        text = append_recursive(f"{package}/{name}", _MAX_DEPTH)
        definition = MessageDefinition(
            type_name=full_name,
            encoding="ros2msg",
            text=text,
            type_hash=self.type_hash(full_name),
            dependencies=tuple(order),
        )
        self._definitions[full_name] = definition
        return definition


def get_message_definition(type_name: str) -> MessageDefinition:
    """Return the full ``ros2msg`` schema text and RIHS01 hash of ``pkg/msg/Name``.

    Convenience wrapper around a fresh :class:`MessageDefinitionSource`.

    Raises:
        BagError: ``unknown message type ...``.
    """
    return MessageDefinitionSource().get(type_name)


def get_type_hash(type_name: str) -> str:
    """Return the ``RIHS01_...`` type hash of ``pkg/msg/Name`` ('' if not shipped)."""
    source = MessageDefinitionSource()
    source.msg_text(type_name)  # unknown types raise instead of returning ''
    return source.type_hash(type_name)
