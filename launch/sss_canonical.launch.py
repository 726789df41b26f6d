"""Launch the ``sss_canonical`` node with its parameter file, a namespace and remappings.

    ros2 launch sss_canonical_ros sss_canonical.launch.py namespace:=auv \
        raw_topic:=sonar/sidescan altitude_topic:=/nav/altitude \
        params_file:=/path/to/my_sonar.yaml

Playing a recorded bag into the node: ``use_sim_time:=true`` makes the node's clock the bag's
(``ros2 bag play BAG --clock``), so headerless altitudes are stamped in the recording's time
like the pings (docs/real-sonars.md, "Playing an imported bag into the node").

Topics are relative, so ``namespace:=auv`` gives ``/auv/sss/raw`` etc.; the ``*_topic``
arguments remap each one (relative names resolve inside the namespace).

The parameter file is read here rather than handed to the node as ``--params-file``: its
``sss_canonical:`` section would not match the node once it is in a namespace
(``/auv/sss_canonical``). Reading it with the package's own loader also refuses a bad file at
launch, with the reason.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.launch_description import LaunchDescription
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "sss_canonical_ros"

# (launch argument, the node's topic it remaps, description)
TOPICS = (
    ("raw_topic", "sss/raw", "sidescan pings in (sensor_msgs/Image)"),
    ("altitude_topic", "altitude", "altitude in (Float32, Float64 or Range: altitude_type)"),
    ("canonical_topic", "sss/canonical", "canonical pings out (32FC1 Image)"),
    ("waterfall_topic", "sss/waterfall", "waterfall out (mono8 Image)"),
    ("cloud_topic", "sss/canonical/cloud", "canonical pings out as points (PointCloud2)"),
    ("altitude_estimate_topic", "sss/altitude_estimate", "the sonar's altitude out (Range)"),
    ("canonical_pose_topic", "sss/canonical_pose", "each canonical ping's pose out "
     "(PoseStamped; pose_topic set)"),
    ("diagnostics_topic", "/diagnostics", "status out (DiagnosticArray, 1 Hz)"),
)


def generate_launch_description() -> LaunchDescription:
    default_params = PathJoinSubstitution(
        [FindPackageShare(PACKAGE), "config", "sss_canonical.yaml"]
    )
    arguments = [
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the node and its topics"),
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS 2 parameter file (sss_canonical: ros__parameters)"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="debug, info, warn, error or fatal"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="true: the clock is /clock (ros2 bag play --clock)"),
    ] + [
        DeclareLaunchArgument(arg, default_value=topic, description=description)
        for arg, topic, description in TOPICS
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_sss_canonical_node)])


def _sss_canonical_node(context) -> list[Node]:
    from sss_canonical_ros.core.parameters import validate_parameters
    from sss_canonical_ros.io.parameter_file import load_parameter_file

    values = load_parameter_file(LaunchConfiguration("params_file").perform(context))
    validate_parameters({k: v for k, v in values.items() if k != "qos_overrides"})
    sim_time = LaunchConfiguration("use_sim_time").perform(context).strip().lower()
    if sim_time not in ("true", "false", "1", "0"):
        raise ValueError(f"use_sim_time must be true or false, got {sim_time!r}")
    return [Node(
        package=PACKAGE,
        executable="sss_canonical_node",
        name="sss_canonical",
        namespace=LaunchConfiguration("namespace"),
        # By name, so they apply in any namespace; use_sim_time is rclpy's own parameter.
        parameters=[values, {"use_sim_time": sim_time in ("true", "1")}],
        remappings=[(topic, LaunchConfiguration(arg)) for arg, topic, _ in TOPICS],
        ros_arguments=["--log-level", LaunchConfiguration("log_level")],
        output="screen",
        emulate_tty=True,
    )]
