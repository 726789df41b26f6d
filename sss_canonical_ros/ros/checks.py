"""What the node checks, with rclpy's own rules, of what it is given (docs/spec.md section 3).

- **Topic names set by a parameter** (``pose_topic``): expanded against the node's name and
  namespace and validated as rclpy validates the name of a new subscription
  (``expand_topic_name``, ``validate_full_topic_name``: characters, ``~``, the DDS length limit
  of 247 characters). A name that would fail there is refused when the parameter is set, at
  start or at run time, never when the subscription is made.
- **Overrides nobody declared.** A ``-p NAME:=VALUE`` or ``--params-file`` entry for this node
  whose name the node never declared (``lamberian_law``) is ignored by rclpy without a word; the
  node warns of each, naming the declared parameter it is closest to. rclpy has no public
  accessor for a node's overrides (rclcpp's ``get_parameter_overrides``); ``Node`` keeps them
  in ``_parameter_overrides`` since Dashing, which is read here and nowhere else.
"""

from __future__ import annotations

from rclpy.exceptions import NameValidationException
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.validate_full_topic_name import validate_full_topic_name

from sss_canonical_ros.core.spelling import did_you_mean
from sss_canonical_ros.errors import ConfigError

__all__ = ["check_topic_name", "undeclared_overrides"]


def check_topic_name(node: Node, parameter: str, name: str) -> str:
    """The fully expanded ``name`` of the topic ``parameter`` gives, or ConfigError saying why
    rclpy would refuse it. An empty name (no topic) is returned as it is."""
    if not name:
        return name
    try:
        full = expand_topic_name(name, node.get_name(), node.get_namespace())
        validate_full_topic_name(full)
    except (NameValidationException, ValueError) as e:
        why = str(e).splitlines()[0].rstrip(":")
        shown = name if len(name) <= 60 else f"{name[:57]}... ({len(name)} characters)"
        raise ConfigError(f"{parameter} {shown!r} is not a topic name rclpy accepts: "
                          f"{why}") from None
    return full


def undeclared_overrides(node: Node) -> list[str]:
    """One warning per parameter override of ``node`` that it has not declared, in name order,
    each naming the declared parameter closest to it."""
    overrides = getattr(node, "_parameter_overrides", None) or {}
    declared = list(node.list_parameters([], 0).names)  # depth 0: every name, rclpy's own too
    return [f"parameter {name!r} is not a parameter of {node.get_name()}"
            f"{did_you_mean(name, declared)}: ignored"
            for name in sorted(set(overrides) - set(declared))]
