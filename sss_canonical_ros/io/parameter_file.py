"""Node parameters from where a user writes them: a ROS 2 parameter YAML file and
``-p NAME:=VALUE`` overrides, checked by ``core.parameters.validate_parameters``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import yaml

from sss_canonical_ros.core.parameters import NODE_NAME, validate_parameters
from sss_canonical_ros.errors import ConfigError, SssCanonicalError
from sss_canonical_ros.files import read_bounded

__all__ = [
    "MAX_PARAMETER_FILE_BYTES",
    "load_parameter_file",
    "parse_override",
    "resolve_parameters",
]

#: A parameter file larger than this is refused unread (no ROS parameter file is that big).
MAX_PARAMETER_FILE_BYTES = 1024 * 1024


def _yaml_line(e: yaml.YAMLError) -> str:
    """A YAML error in one line: what, and where (line and column, 1-based)."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or str(e)
    context = getattr(e, "context", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    text = f"{where}{problem}" + (f" ({context})" if context else "")
    return " ".join(text.split())


def load_parameter_file(path: str | Path, node_name: str = NODE_NAME) -> dict[str, object]:
    """The parameters for ``node_name`` in a ROS 2 parameter YAML file, unchecked.

    Accepts ``sss_canonical: ros__parameters: ...``, ``/**: ros__parameters: ...`` and
    namespaced keys such as ``/sonar/sss_canonical``; specific keys win over ``/**``.
    """
    path = Path(path)
    try:
        # Bounded, regular files only: a FIFO or /dev/zero given as --params must not hang.
        text = read_bounded(path, MAX_PARAMETER_FILE_BYTES, "parameter file").decode()
        doc = yaml.safe_load(text)
    except SssCanonicalError as e:
        raise ConfigError(str(e)) from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"parameter file {path} is not text: {e.reason} at byte "
                          f"{e.start}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"parameter file {path} is not valid YAML: {_yaml_line(e)}") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"parameter file {path} must map node names to ros__parameters")
    out: dict[str, object] = {}
    matched = False
    wildcard = [k for k in doc if k in ("/**", "**")]
    specific = [
        k for k in doc if isinstance(k, str) and k.strip("/").split("/")[-1] == node_name
    ]
    for key in wildcard + specific:
        section = doc[key]
        params = section.get("ros__parameters") if isinstance(section, dict) else None
        if not isinstance(params, dict):
            raise ConfigError(f"parameter file {path}: {key!r} has no ros__parameters mapping")
        out.update(params)
        matched = True
    if not matched:
        raise ConfigError(
            f"parameter file {path} has no section for {node_name!r} or '/**' "
            f"(found {', '.join(map(str, doc)) or 'nothing'})"
        )
    return out


def parse_override(text: str) -> tuple[str, object]:
    """``"name:=value"`` (as after ``-p``) -> ``(name, value)``, the value read as YAML."""
    name, sep, raw = text.partition(":=")
    if not sep or not name.strip():
        raise ConfigError(f"a parameter override is NAME:=VALUE, got {text!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return name.strip(), value


def resolve_parameters(
    params_file: str | Path | None, overrides: Sequence[str] = ()
) -> dict[str, object]:
    """The node parameters given: the ``--params`` file, then each ``-p NAME:=VALUE``, checked
    (ConfigError on the first refused value). Only the given names are returned."""
    given: dict[str, object] = {}
    if params_file is not None:
        given.update(load_parameter_file(params_file))
    for text in overrides:
        name, value = parse_override(text)
        given[name] = value
    validate_parameters(given)
    return given
