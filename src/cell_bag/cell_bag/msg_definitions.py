"""Full ``ros2msg`` definitions of message types, read from the ``.msg`` files on disk.

rosbag2 embeds in each MCAP schema the text of the type's ``.msg`` file followed by every type it
depends on, each introduced by a line of 80 ``=`` and a line ``MSG: pkg/Type``, depth first,
each dependency once. Readers such as ``mcap_ros2`` and ``rosbags`` decode messages from that
text alone, so it must be complete. This module builds the same text without
``rosidl_runtime_py`` (absent here): it looks the ``.msg`` files up under

1. ``<prefix>/share/<pkg>/msg/`` for every prefix in ``AMENT_PREFIX_PATH``,
2. ``<sys.prefix>/share/`` (where the ROS wheels put them),
3. the install prefix of the package's Python module (a colcon ``install/<pkg>`` tree), and
4. any extra prefixes the caller gives.

The type hash (``RIHS01_...``) that rosbag2 stores as ``topic_type_hash`` comes from the
``<Type>.json`` type description next to the ``.msg`` file, when present.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Set, Tuple

from cell_bag.errors import DefinitionNotFoundError

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


def split_type_name(type_name: str) -> Tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, "msg", Type)."""
    m = _TYPE_RE.match(type_name.strip())
    if not m:
        raise ValueError(f"not a ROS message type name: {type_name!r} (expected pkg/msg/Type)")
    return m.group(1), m.group(2) or "msg", m.group(3)


def field_types(text: str, package: str) -> List[str]:
    """Non-primitive field types of one ``.msg`` text as ``pkg/Type``, in order, no repeats.

    Constants (``uint8 X=1``) and primitive fields are skipped; a bare ``Type`` belongs to
    ``package`` (a bare ``Header`` means ``std_msgs/Header``, as rosidl allows).
    """
    out: List[str] = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        token = line.split()[0]
        token = token.split("[", 1)[0]          # arrays: T[], T[3], T[<=3]
        token = token.split("<=", 1)[0]         # bounded strings: string<=10
        if token in PRIMITIVE_TYPES:
            continue
        if "/" in token:
            pkg, _, name = split_type_name(token)
            dep = f"{pkg}/{name}"
        elif token == "Header" and package != "std_msgs":
            dep = "std_msgs/Header"
        else:
            dep = f"{package}/{token}"
        if dep not in out:
            out.append(dep)
    return out


class MessageDefinitions:
    """Finds ``.msg`` files and assembles full definitions; results are cached.

    Args:
        extra_prefixes: further install prefixes (directories holding ``share/<pkg>``).
    """

    def __init__(self, extra_prefixes: Iterable[str | os.PathLike] = ()):
        self.extra_prefixes = [Path(p) for p in extra_prefixes]
        self._texts: Dict[str, str] = {}
        self._files: Dict[str, Path] = {}

    def share_dirs(self, package: str) -> List[Path]:
        """Candidate ``share/<package>`` directories, in search order."""
        prefixes: List[Path] = []
        for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
            if entry:
                prefixes.append(Path(entry))
        prefixes.append(Path(sys.prefix))
        try:
            spec = importlib.util.find_spec(package)
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.origin:
            # <prefix>/lib/pythonX.Y/site-packages/<pkg>/__init__.py -> <prefix>
            for parent in Path(spec.origin).resolve().parents[:6]:
                prefixes.append(parent)
        prefixes.extend(self.extra_prefixes)
        seen: Set[Path] = set()
        dirs = []
        for prefix in prefixes:
            d = prefix / "share" / package
            if d not in seen:
                seen.add(d)
                dirs.append(d)
        return dirs

    def definition_file(self, type_name: str) -> Path:
        """The ``.msg`` file of ``type_name``; raises DefinitionNotFoundError."""
        pkg, kind, name = split_type_name(type_name)
        key = f"{pkg}/{kind}/{name}"
        if key in self._files:
            return self._files[key]
        dirs = self.share_dirs(pkg)
        for d in dirs:
            f = d / kind / f"{name}.msg"
            if f.is_file():
                self._files[key] = f
                return f
        raise DefinitionNotFoundError(key, [d / kind for d in dirs])

    def text(self, type_name: str) -> str:
        """The raw ``.msg`` text of one type."""
        pkg, kind, name = split_type_name(type_name)
        key = f"{pkg}/{kind}/{name}"
        if key not in self._texts:
            self._texts[key] = self.definition_file(key).read_text()
        return self._texts[key]

    def full_text(self, type_name: str) -> str:
        """The rosbag2-style ``ros2msg`` definition: the type plus all its dependencies."""
        pkg, _, _ = split_type_name(type_name)
        seen: Set[str] = set()

        def expand(tname: str, depth: int) -> str:
            if depth > 50:
                raise RecursionError(f"message definitions nest too deep at {tname}")
            p, _, _ = split_type_name(tname)
            body = self.text(tname)
            parts = [body]
            for dep in sorted(field_types(body, p)):   # rosbag2 keeps them in a std::set
                if dep in seen:
                    continue
                seen.add(dep)
                parts.append(f"\n{SEPARATOR}\nMSG: {dep}\n" + expand(dep, depth + 1))
            return "".join(parts)

        return expand(type_name, 0)

    def type_hash(self, type_name: str) -> Optional[str]:
        """The ``RIHS01_...`` hash from the type's ``.json`` description, or None."""
        pkg, kind, name = split_type_name(type_name)
        try:
            f = self.definition_file(type_name).with_suffix(".json")
            doc = json.loads(f.read_text())
        except (DefinitionNotFoundError, OSError, ValueError):
            return None
        full = f"{pkg}/{kind}/{name}"
        for entry in doc.get("type_hashes", []):
            if entry.get("type_name") == full:
                return entry.get("hash_string")
        return None


def definition_names(full_text: str, root: str) -> Sequence[str]:
    """The type names a full definition contains: the root, then each ``MSG:`` section."""
    names = [root]
    names.extend(re.findall(r"^MSG: (\S+)$", full_text, flags=re.MULTILINE))
    return names
