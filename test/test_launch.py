"""The launch file and the parameter file: they parse, name the right things, and validate."""

from __future__ import annotations

import ast
import importlib.util
import re
from pathlib import Path

import pytest

from sss_canonical_ros.core.parameters import DEFAULTS, validate_parameters
from sss_canonical_ros.io.parameter_file import load_parameter_file

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "sss_canonical.launch.py"
CONFIG = ROOT / "config" / "sss_canonical.yaml"


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def test_launch_file_parses_and_names_the_installed_executable() -> None:
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    (node,) = _calls(tree, "Node")
    keywords = {k.arg: k.value for k in node.keywords}
    wanted = {"package", "executable", "name", "namespace", "parameters", "remappings"}
    assert wanted <= set(keywords)
    assert ast.literal_eval(keywords["executable"]) == "sss_canonical_node"
    assert ast.literal_eval(keywords["name"]) == "sss_canonical"
    setup = (ROOT / "setup.py").read_text()
    assert re.search(r'"sss_canonical_node = sss_canonical_ros\.ros\.node:main"', setup)
    assert 'PACKAGE = "sss_canonical_ros"' in LAUNCH.read_text()
    # Read by the package's loader, so the file's sss_canonical: section applies in a namespace.
    assert "load_parameter_file" in LAUNCH.read_text() and _calls(tree, "OpaqueFunction")
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")
                if isinstance(c.args[0], ast.Constant)}
    assert {"namespace", "params_file", "use_sim_time"} <= declared
    # use_sim_time reaches the node as rclpy's boolean parameter, beside the file's.
    text = LAUNCH.read_text()
    assert '{"use_sim_time": sim_time in ("true", "1")}' in text


def test_the_launch_file_remaps_every_topic_the_node_has() -> None:
    from sss_canonical_ros.ros.interface import TOPICS

    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    (assign,) = [n for n in tree.body if isinstance(n, ast.Assign)
                 and getattr(n.targets[0], "id", "") == "TOPICS"]
    remapped = ast.literal_eval(assign.value)
    assert sorted(topic for _, topic, _ in remapped) == sorted(t.name for t in TOPICS)
    arguments = [arg for arg, _, _ in remapped]
    assert len(set(arguments)) == len(arguments) and all(a.endswith("_topic") for a in arguments)
    # Each becomes a launch argument (default: the node's own name) and a remapping.
    (node,) = _calls(tree, "Node")
    keywords = {k.arg: k.value for k in node.keywords}
    assert "for arg, topic, _ in TOPICS" in ast.unparse(keywords["remappings"])


def test_launch_description_builds_where_launch_is_installed() -> None:
    if importlib.util.find_spec("launch_ros") is None:
        pytest.skip("launch_ros is not installed here")
    spec = importlib.util.spec_from_file_location("sss_canonical_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from launch import LaunchDescription

    description = module.generate_launch_description()
    assert isinstance(description, LaunchDescription)
    names = {a.name for a in description.get_launch_arguments()}
    assert {"namespace", "params_file", "raw_topic", "altitude_topic"} <= names


def test_parameter_file_holds_every_parameter_and_validates() -> None:
    values = load_parameter_file(CONFIG)
    assert set(values) == set(DEFAULTS)
    assert validate_parameters(values) == DEFAULTS  # the documented defaults are the real ones
