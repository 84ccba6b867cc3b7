"""The cell's one description, ROS-free (except :mod:`cell_description.qos`).

- :mod:`cell_description.products`: the product format (schema, loader), the built-in products and
  their mesh generator;
- :mod:`cell_description.hands`: the balloon-hand catalogue (SGB10..40);
- :mod:`cell_description.geometry`: the cell geometry (``config/cell_geometry.yaml``) and the iiwa 14
  URDF;
- :mod:`cell_description.vocabulary`: operation kinds, trial kinds, the 11 directional tests (one
  table, one axis convention: KUKA A, B, C = about z, y, x);
- :mod:`cell_description.topics`: topic, service and action names;
- :mod:`cell_description.qos`: the QoS profiles (imports rclpy);
- :mod:`cell_description.errors`: :class:`~cell_description.errors.CellDescriptionError` and its
  subclasses.

Every other package reads the description from here; none imports the planner or the arm bridge to
read a product, a hand model, a frame or the URDF.
"""
