# Cell geometry of the shared-fixture disassembly cell (owned by iiwa_bridge).
#
# Every frame is a pose relative to its parent: xyz [m], rpy [rad] (roll about x, pitch about y,
# yaw about z, fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)). The root is "world": the robot table
# surface under the robot base, z up. The chain follows the cell (DESIGN.md "Cell geometry"):
# robot table -> DynPick F/T sensor -> magnetic worktable -> height modules + balloon hands ->
# product. The sensor is NOT at the wrist: it measures what the object passes to the fixture.
#
# The values are a nominal layout: measure them on the cell and edit here (or point the node's
# `cell_geometry_file` parameter / $IIWA_CELL_GEOMETRY at another file).
frames:
  # robot base (KUKA frame of A1 at the base plate), on the robot table
  iiwa_base: {parent: world, xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  # DynPick sensing origin, bolted to the robot table in front of the robot; z up
  ft_sensor: {parent: world, xyz: [0.42, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  # top surface of the magnetic worktable, carried by the sensor
  worktable: {parent: ft_sensor, xyz: [0.0, 0.0, 0.04], rpy: [0.0, 0.0, 0.0]}
  # product object frame (z up, screw axes along +z): where the product sits on the three balloon
  # hands. 0.13 m horizontal offset from the sensor axis: the paper's 18 N axial screw push gives
  # about 2.3 N·m at the sensor, i.e. a lever of about 0.13 m.
  object: {parent: worktable, xyz: [0.13, 0.0, 0.16], rpy: [0.0, 0.0, 0.0]}
  # where removed components are put down (component removal "place"), off the fixture
  place: {parent: worktable, xyz: [0.10, 0.25, 0.10], rpy: [0.0, 0.0, 0.0]}

# Tool TCPs relative to the iiwa_flange frame. They replace the URDF's nominal placements.
tools:
  screwdriver: {frame: tcp_screwdriver, xyz: [0.0, 0.0, 0.30], rpy: [0.0, 0.0, 0.0]}
  gripper: {frame: tcp_gripper, xyz: [0.0, 0.0, 0.16], rpy: [0.0, 0.0, 0.0]}
