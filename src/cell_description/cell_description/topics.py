"""Names of the cell's topics, services and actions: each written once, here.

Relative names, so that a node's namespace applies (STYLE.md); with the default namespace they
resolve to the absolute names the READMEs and DESIGN.md document (``/ft_sensor/wrench``,
``/cell/trial``, ...). A bag records the absolute name: :func:`absolute` gives it. Plain strings,
no ROS.

Example:
    >>> from cell_description import topics
    >>> topics.FT_WRENCH, topics.absolute(topics.FT_WRENCH)
    ('ft_sensor/wrench', '/ft_sensor/wrench')
"""
from __future__ import annotations

# ---------------------------------------------------------------- the fixture (balloon_hand_io)
#: fixture_msgs/msg/FixtureLayout, latched: the planner's layout (also read by the fixture and the twin)
FIXTURE_LAYOUT = "fixture/layout"
#: fixture_msgs/msg/FixtureState
FIXTURE_STATE = "fixture/state"
#: fixture_msgs/msg/FixtureFault, latched
FIXTURE_FAULT = "fixture/fault"
#: fixture_msgs/msg/HandCommand
FIXTURE_COMMAND = "fixture/command"
#: std_srvs/srv/Trigger
FIXTURE_RESET_FAULTS = "fixture/reset_faults"
#: std_srvs/srv/SetBool (service)
FIXTURE_ARM = "fixture/arm"
#: fixture_msgs/action/ApplyLayout
FIXTURE_APPLY_LAYOUT = "fixture/apply_layout"
#: fixture_msgs/action/Grip
FIXTURE_GRIP = "fixture/grip"

# ---------------------------------------------------------------- the F/T sensor (ft_sensor_node)
#: geometry_msgs/msg/WrenchStamped, the sensor under the fixture
FT_WRENCH = "ft_sensor/wrench"
#: std_srvs/srv/Trigger
FT_TARE = "ft_sensor/tare"

# ---------------------------------------------------------------- the arm (iiwa_bridge)
#: fixture_msgs/action/RunOperation
IIWA_RUN_OPERATION = "iiwa/run_operation"
#: std_msgs/msg/String: the client's lease on its operation
IIWA_OPERATION_LEASE = "iiwa/operation_lease"
#: std_msgs/msg/Bool: whether an operation runs
IIWA_OPERATION_ACTIVE = "iiwa/operation_active"
#: geometry_msgs/msg/PoseStamped
IIWA_TCP_POSE = "iiwa/tcp_pose"
#: std_srvs/srv/SetBool (service)
IIWA_ARM = "iiwa/arm"
#: sensor_msgs/msg/JointState
JOINT_STATES = "joint_states"

# ---------------------------------------------------------------- the planner
#: fixture_msgs/action/PlanLayout
PLANNER_PLAN = "planner/plan"
#: fixture_msgs/srv/GetLayout
PLANNER_GET_LAYOUT = "planner/get_layout"
#: fixture_msgs/action/RepairLayout
PLANNER_REPAIR = "planner/repair"
#: fixture_msgs/msg/FixtureLayout: a layout the cell adopted (a repair the sequencer applies);
#: the planner publishes it on fixture/layout as the layout in force (it stays that topic's one publisher)
PLANNER_ADOPT_LAYOUT = "planner/adopt_layout"

# ---------------------------------------------------------------- the sequencer and the twin
#: fixture_msgs/msg/TrialMarker: trial boundaries
CELL_TRIAL = "cell/trial"
#: fixture_msgs/msg/StageRequest
CELL_STAGE = "cell/stage"
#: fixture_msgs/msg/StageStatus, latched
CELL_STAGE_STATUS = "cell/stage_status"
#: fixture_msgs/srv/Reposition
CELL_REPOSITION = "cell/reposition"
#: std_msgs/msg/String (JSON): what the twin's physics shows
TWIN_SUPPORT = "cell_twin/support"

# ---------------------------------------------------------------- identification (the sequencer)
#: fixture_msgs/msg/PayloadEstimate, latched, every stage kept: the product weighed per stage
CELL_PAYLOAD_ESTIMATE = "cell/payload_estimate"
#: geometry_msgs/msg/WrenchStamped, latched: the empty fixture's wrench the product is weighed against
CELL_FT_BASELINE = "cell/ft_baseline"
#: std_srvs/srv/Trigger: take the empty-fixture baseline now (layout applied, product not yet on)
CELL_RECORD_BASELINE = "cell/record_baseline"

# ---------------------------------------------------------------- ROS-wide
#: diagnostic_msgs/msg/DiagnosticArray (absolute: one aggregator for the whole graph)
DIAGNOSTICS = "/diagnostics"


def absolute(name: str) -> str:
    """The name resolved in the default namespace (``ft_sensor/wrench`` -> ``/ft_sensor/wrench``)."""
    return name if name.startswith("/") else "/" + name
