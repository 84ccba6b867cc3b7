"""The simulated cell: the MuJoCo twin plus every simulated device peer, in one process.

This is the physical world the unchanged cell nodes talk to, through their real protocols:

- the DynPick emulator on a pty, whose wrench is the twin's F/T sensor under the fixture
  (the `ft_sensor` node reads it like the real sensor); from a layout until the first vacuum it
  reads the empty fixture (the operator puts the product on just before the grip), the baseline
  the cell weighs the product against;
- the CANopen height modules and vacuum I/O (balloon_hand_io's VirtualFixture) on a python-can
  bus: the valves the `balloon_hand_io` node commands switch the twin's suction on and off, and
  the twin's seal state is what makes vacuum build in the simulated vacuum line;
- the OnRobot screwdriver (XML-RPC) and Robotiq Hand-E (Modbus RTU on a pty) simulators that the
  `iiwa_bridge` node drives: the screwdriver's shank force and torque act on the product at the
  screw under the bit, the gripper's closing grasps the product or the component under it;
- the arm is the bridge's simulated backend: this class only reads its joint states and places
  the tool where the kinematics say the TCP is.

Loss of support is whatever the twin's physics shows; nothing here looks at the planner's
prediction. No rclpy in this module: `cell_twin_node` wires it to ROS.
"""
from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Optional

import numpy as np
from cell_description.vocabulary import COMPONENT_REMOVAL, SCREW_REMOVAL, SCREW_TIGHTENING

from .errors import TwinStateError
from .spec import CellGeometry, RemovableComponent, StageSpec, TwinConfig, hands_from_layout
from .scenario import weaken_hands
from .twin import CellTwin

log = logging.getLogger(__name__)

_VACUUM = 1  # balloon_hand_io Valve.VACUUM


@dataclass(frozen=True)
class SimulatedCellConfig:
    """Where the simulated devices appear and how the world is stepped."""

    dynpick_link: str                         # symlink to the emulator's pty (the ft_sensor port)
    hande_link: str                           # symlink to the Hand-E simulator's pty
    screwdriver_port: int = 41414             # XML-RPC port of the screwdriver simulator (127.0.0.1)
    can_interface: str = "udp_multicast"      # bus of the CANopen fixture simulator
    can_channel: str = ""                     # "" = python-can's default multicast group
    period_s: float = 0.002                   # wall-clock period of the physics loop [s]
    max_steps_per_period: int = 20            # beyond this the world falls behind real time
    press_engage_m: float = 0.006             # bit within this of a screw head: the shank pushes it
    grasp_engage_m: float = 0.01              # gripper TCP within this of the product's box: fingers meet it
    finger_object_width_m: float = 0.02       # what the Hand-E's fingers close on [m]
    component_grasp_m: float = 0.02           # ... and within this of a component's grip point: the component
    grip_force_threshold_n: float = 1.0       # Hand-E grip force above this = closed on something
    sensor_noise_n: float = 0.02              # emulator noise (force) [N]
    sensor_noise_nm: float = 0.002            # emulator noise (torque) [N*m]
    relocate_clearance_m: float = 0.005       # held this far above every pad: the hands may move


def stage_specs(product, scenario=None) -> list[StageSpec]:
    """Twin stages from a loaded product (:class:`cell_description.products.Product`): stage s
    carries the component its removal operation takes away (mass and CoG from stages s and s+1;
    attach strength = the operation's measured peak force, paper Table tab:operational_wrenches);
    every stage carries the product's ``surface:`` assumptions (pad friction, grip twist torque).

    ``scenario`` (:class:`cell_twin.scenario.Scenario`, checked against the product) makes the
    stages what that scenario says is true instead of what the file says (see
    :mod:`cell_twin.scenario`: components first, then each stage's own mass and CoG)."""
    from .scenario import check_for_product, component_adjusted, true_stage_values

    if scenario is not None:
        check_for_product(scenario, product)
    masses, cogs = component_adjusted(scenario, product)
    surface = dict(surface_friction=getattr(product, "surface_friction", None),
                   grip_twist_torque_nm=getattr(product, "grip_twist_torque_nm", None))
    plain = [StageSpec(st.name, str(st.mesh_path), masses[i], cogs[i], **surface)
             for i, st in enumerate(product.stages)]
    truth = true_stage_values(scenario, product)
    specs = []
    for i, st in enumerate(product.stages):
        spec = plain[i]
        removals = [op for op in st.operations if op.kind == COMPONENT_REMOVAL]
        comp = None
        if removals and i + 1 < len(plain):
            op = removals[0]
            comp = RemovableComponent.from_stages(plain[i], plain[i + 1], np.asarray(op.point, float),
                                                  float(np.linalg.norm(op.force)),
                                                  name=op.component or op.name)
        if comp is not None or scenario is not None:
            spec = replace(spec, component=comp, mass_kg=truth[i].mass_kg, cog_obj=truth[i].cog_m)
        specs.append(spec)
    return specs


def _same_hands(a: dict, b: dict) -> bool:
    """Whether two layouts put the same models at the same places (ids, models, positions)."""
    def key(layout):
        return sorted((int(h["id"]), str(h["model"]), tuple(round(float(v), 6) for v in h["position"]))
                      for h in layout["hands"])
    return key(a) == key(b)


def twin_geometry(cell_geometry) -> CellGeometry:
    """The twin's world from the cell description's geometry
    (:func:`cell_description.geometry.load_cell_geometry`, the one the arm bridge uses too)."""
    sensor = _Frame(cell_geometry.world_T("ft_sensor"))
    worktable = _Frame(cell_geometry.world_T("worktable"))
    obj = _Frame(cell_geometry.world_T("object"))
    sensor_quat = _rot_to_quat_wxyz(sensor.rotation)
    yaw = float(np.arctan2(obj.rotation[1, 0], obj.rotation[0, 0]))
    return CellGeometry(sensor_pos_world=tuple(sensor.translation), sensor_quat_world=sensor_quat,
                        worktable_top_z_m=float(worktable.translation[2]),
                        object_xy_world=tuple(obj.translation[:2]), object_yaw_rad=yaw,
                        object_z_world=float(obj.translation[2]))


class _Frame:
    """A pose from a (4, 4) world transform, read as ``translation`` (3,) and ``rotation`` (3, 3)."""

    def __init__(self, T):
        T = np.asarray(T, dtype=float)
        self.translation = T[:3, 3]
        self.rotation = T[:3, :3]


def _rot_to_quat_wxyz(R) -> tuple[float, float, float, float]:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(np.asarray(R)).as_quat()
    return (float(w), float(x), float(y), float(z))


class SimulatedCell:
    """Owns the twin and the device simulators; one physics thread touches the twin.

    Thread-safe entry points: ``set_joint_positions``, ``set_layout``, ``reposition``,
    ``support``, ``stop``.
    """

    def __init__(self, product, cell_geometry, config: SimulatedCellConfig,
                 fixture_config=None, twin_config: Optional[TwinConfig] = None, stage: int = 0,
                 kinematics_factory: Optional[Callable[[], Any]] = None, scenario=None):
        self.product = product
        #: the truth override (:mod:`cell_twin.scenario`): the twin's stages and seals, nobody else's
        self.scenario = scenario
        self.stages = stage_specs(product, scenario)
        self.cell_geometry = cell_geometry
        self.geometry = twin_geometry(cell_geometry)
        self.config = config
        self.twin_config = twin_config or TwinConfig.default()
        self.fixture_config = fixture_config
        self.stage = stage
        self._kinematics_factory = kinematics_factory
        self._layout: Optional[dict] = None
        self._pending_layout: Optional[dict] = None   # a reconfiguration waiting for the lift
        self._handed_over = False                     # the Hand-E holds the product, valves vented
        self._first_models: Optional[dict] = None     # hand id -> model of the first layout
        self._q: Optional[np.ndarray] = None
        self._q_lock = threading.Lock()
        self._commands: "queue.Queue[tuple[Callable[[], Any], queue.Queue]]" = queue.Queue()
        self._support: dict = {"ready": False}
        self._support_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.twin: Optional[CellTwin] = None
        self._press_point: Optional[np.ndarray] = None
        self._grasped = False
        self.lag_s = 0.0
        self._events_logged = 0
        # the fixture is set up empty: the product goes on the hands just before they grip, so
        # from a layout until the first vacuum the sensor reads the empty fixture (the baseline)
        self.product_on_fixture = False

    # ------------------------------------------------------------------ life cycle
    def start(self) -> "SimulatedCell":
        from balloon_hand_io.config import BusConfig, load_config
        from balloon_hand_io.sim.virtual_fixture import VirtualFixture
        from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator
        from iiwa_bridge.sim.virtual_hande import VirtualHandE
        from iiwa_bridge.sim.virtual_screwdriver import VirtualScrewdriver

        self.emulator = DynPickEmulator(noise_force_n=self.config.sensor_noise_n,
                                        noise_torque_nm=self.config.sensor_noise_nm, seed=1,
                                        link_path=self.config.dynpick_link).start()
        self.fixture = VirtualFixture(self.fixture_config or load_config())
        self.fixture.start(BusConfig(self.config.can_interface, self.config.can_channel))
        self.screwdriver = VirtualScrewdriver(port=self.config.screwdriver_port).start()
        self.hande = VirtualHandE(link_path=self.config.hande_link).start()
        self._thread = threading.Thread(target=self._run, name="simulated-cell", daemon=True)
        self._thread.start()
        log.info("simulated cell up: DynPick %s, Hand-E %s, screwdriver %s, CAN %s %s",
                 self.config.dynpick_link, self.config.hande_link, self.screwdriver.url,
                 self.config.can_interface, self.config.can_channel or "(default group)")
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        for device in ("hande", "screwdriver", "fixture", "emulator"):
            dev = getattr(self, device, None)
            if dev is not None:
                try:
                    dev.stop()
                except Exception as exc:  # keep stopping the others
                    log.warning("stopping %s: %s", device, exc)

    # ------------------------------------------------------------------ inputs (any thread)
    def set_joint_positions(self, q) -> None:
        with self._q_lock:
            self._q = np.asarray(q, float).copy()

    def set_layout(self, layout: dict, timeout_s: float = 30.0) -> str:
        """Place the product at the current stage on hands at the layout's positions. Until a
        hand's vacuum goes on the F/T sensor reads the empty fixture (``product_on_fixture``).

        A layout whose hands differ from those the product lies on is a reconfiguration (a
        repair): the hands move only while the Hand-E holds the product clear of them (no seal).
        Arriving then, they move at once under the held product; arriving while the product rests
        on the hands, the layout waits until the arm holds it clear (or until the next
        repositioning sets the product up on it): a hand cannot move under a product resting on it."""
        return self._call(lambda: self._apply_layout(layout), timeout_s)

    def _apply_layout(self, layout: dict) -> str:
        twin = self.twin
        if twin is None or self._layout is None or _same_hands(layout, self._layout):
            self._pending_layout = None
            text = self._build(layout, self.stage, None)
            # the fixture is set up empty: the product goes on just before the grip
            self.product_on_fixture = any(self.twin.vacuum())
            return text
        self._pending_layout = layout
        moved = self._relocate_if_held(twin)
        if moved:
            return moved
        return ("new layout waits: the product rests on the hands; they move once the arm holds it "
                "clear of them")

    def _relocate_if_held(self, twin) -> str:
        """Move the hands to the pending layout if the tool holds the product clear of them."""
        layout = self._pending_layout
        if layout is None or twin.grasped != "object" or any(twin.sealed()):
            return ""
        gaps = np.asarray(twin.support_state().gaps_m, float)
        gaps = gaps[np.isfinite(gaps)]
        if gaps.size and float(gaps.min()) < self.config.relocate_clearance_m:
            return ""                     # held, but not yet lifted clear of the pads
        hands = self._hands_for(layout)
        twin.relocate_hands(hands)
        for h, sealed in zip(hands, twin.sealed()):
            self.fixture.set_sealed(h.id, sealed)
        old = {h["id"]: h for h in self._layout["hands"]}
        moved = [h["id"] for h in layout["hands"] if h["id"] not in old or old[h["id"]]["model"] != h["model"]
                 or not np.allclose(old[h["id"]]["position"], h["position"], atol=1e-6)]
        self._layout, self._pending_layout = layout, None
        return f"hands {moved} moved under the held product (stage {self.stage})"

    def _hands_for(self, layout: dict):
        """The twin's hands of ``layout``: the scenario's weaker seals, the valves as they are. A
        weak seal belongs to the balloon the first layout put on that hand: a repair that swaps the
        hand's model fits a new balloon, which seals as its model says."""
        if self._first_models is None:
            self._first_models = {int(h["id"]): str(h["model"]) for h in layout["hands"]}
        scenario = self.scenario
        if scenario is not None and scenario.hands:
            now = {int(h["id"]): str(h["model"]) for h in layout["hands"]}
            scenario = replace(scenario, hands={k: v for k, v in scenario.hands.items()
                                                if k not in now or now[k] == self._first_models.get(k)})
        hands = weaken_hands(hands_from_layout(layout, self.twin_config), scenario)
        valves = self.fixture.snapshot().hands
        return [replace(h, vacuum_on=valves[h.id].valve == _VACUUM) if h.id in valves else h
                for h in hands]

    def reposition(self, stage: int, noise_m: float, noise_rad: float, seed: int,
                   timeout_s: float = 30.0) -> str:
        """Set the product up afresh at ``stage``, with a random planar placement error."""
        if not 0 <= stage < len(self.stages):
            raise ValueError(f"stage {stage} does not exist (0..{len(self.stages) - 1})")
        if self._layout is None:
            raise RuntimeError("no layout yet: the fixture has not been set up")
        rng = np.random.default_rng(seed)
        offset = (rng.normal(0.0, noise_m, 2), float(rng.normal(0.0, noise_rad)))
        # a set-up afresh goes on the newest layout (one waiting for a lift included)
        return self._call(lambda: self._build(self._pending_layout or self._layout, stage, offset), timeout_s)

    def support(self) -> dict:
        with self._support_lock:
            return dict(self._support)

    # ------------------------------------------------------------------ physics thread
    def _call(self, fn, timeout_s):
        reply: queue.Queue = queue.Queue()
        self._commands.put((fn, reply))
        ok, value = reply.get(timeout=timeout_s)
        if not ok:
            raise value
        return value

    def _build(self, layout: dict, stage: int, offset) -> str:
        geometry = self.geometry
        if offset is not None:
            dxy, dyaw = offset
            geometry = replace(geometry, object_xy_world=tuple(np.asarray(geometry.object_xy_world) + dxy),
                               object_yaw_rad=geometry.object_yaw_rad + dyaw)
        hands = self._hands_for(layout)
        twin = CellTwin(self.stages[stage], hands, geometry, self.twin_config)
        twin.add_seal_listener(lambda hand_id, sealed, reason: self.fixture.set_sealed(hand_id, sealed))
        for h, s in zip(hands, twin.sealed()):
            self.fixture.set_sealed(h.id, s)
        self.twin, self.stage, self._layout = twin, stage, layout
        self._pending_layout = None
        self._events_logged = 0
        self._press_point, self._grasped = None, False
        self._handed_over = False
        twin.reset_reference()
        return (f"stage {stage} ({self.stages[stage].name}) placed"
                + (f" with offset {offset[0].round(4).tolist()} m, {offset[1]:.3f} rad" if offset else ""))

    def _run(self) -> None:
        kin = self._kinematics_factory() if self._kinematics_factory else None
        world_T_base = np.asarray(self.cell_geometry.world_T_base, dtype=float)     # (4, 4)
        next_t = time.monotonic()
        carry = 0.0
        while not self._stop.is_set():
            while not self._commands.empty():
                fn, reply = self._commands.get_nowait()
                try:
                    reply.put((True, fn()))
                except Exception as exc:
                    log.error("simulated cell command failed: %s", exc)
                    reply.put((False, exc))
            twin = self.twin
            if twin is not None:
                with self._q_lock:
                    q = None if self._q is None else self._q.copy()
                if q is not None and kin is not None:
                    try:
                        self._couple_tools(twin, kin, world_T_base, q)
                    except TwinStateError as exc:
                        # e.g. a Hand-E closed far from the product after the arm bridge
                        # restarted at home: no grasp, and the world keeps running
                        self._grasped = True          # until the fingers open again
                        log.warning("gripper closed where it grasps nothing: %s", exc)
                self._couple_valves(twin)
                if self._pending_layout is not None:
                    moved = self._relocate_if_held(twin)
                    if moved:
                        log.info(moved)
                carry += self.config.period_s
                n = int(carry / twin.timestep)
                carry -= n * twin.timestep
                n = min(n, self.config.max_steps_per_period)
                if n:
                    twin.step(n)
                    self._log_events(twin)
                if not self.product_on_fixture and any(twin.vacuum()):
                    self.product_on_fixture = True
                w = twin.sensor_wrench6() if self.product_on_fixture else twin.empty_fixture_wrench()
                self.emulator.set_wrench(w[:3], w[3:])
                self._publish_support(twin)
            next_t += self.config.period_s
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                self.lag_s = -delay
                if delay < -0.5:  # far behind: do not try to catch up
                    next_t = time.monotonic()

    def _log_events(self, twin: CellTwin) -> None:
        """Say when the grasp lets go or the component's attachment breaks: a trial's verdict
        ("no separation", a pull over its limit) is read against these."""
        for ev in twin.events[self._events_logged:]:
            if ev.kind in ("grip-detach", "attach-break"):
                force = "" if ev.wrench is None else f", force {np.round(ev.wrench[:3], 1).tolist()} N"
                log.info("twin t=%.3f s: %s (%s)%s", ev.time_s, ev.kind, ev.reason, force)
        self._events_logged = len(twin.events)

    def _couple_valves(self, twin: CellTwin) -> None:
        hands = self.fixture.snapshot().hands
        for spec, on in zip(twin.hands, twin.vacuum()):
            sim = hands.get(spec.id)
            if sim is not None and (sim.valve == _VACUUM) != on:
                twin.set_vacuum(spec.id, sim.valve == _VACUUM)

    def _couple_tools(self, twin: CellTwin, kin, world_T_base, q) -> None:
        gripper = _Frame(world_T_base @ kin.fk(q, "tcp_gripper").homogeneous)
        driver = _Frame(world_T_base @ kin.fk(q, "tcp_screwdriver").homogeneous)
        # the Hand-E's fingers meet something only where the product (or its component) is
        self.hande.set_object_width(self.config.finger_object_width_m
                                    if self._within_product(twin, gripper.translation) else None)
        grip_force = self.hande.grip_force_n()
        if grip_force > self.config.grip_force_threshold_n:
            twin.set_tool_pose(gripper.translation, _rot_to_quat_wxyz(gripper.rotation))
            if not self._grasped:
                target = self._grasp_target(twin, gripper.translation)
                twin.grasp(target)
                self._grasped = True
                log.info("Hand-E closed (%.1f N): grasped the %s at %s m", grip_force, target,
                         np.round(gripper.translation, 4).tolist())
        else:
            if self._grasped:
                carried_away = twin.grasped == "component" and not twin.component_attached
                twin.release()
                self._grasped = False
                if carried_away:  # the separated component was placed off the fixture
                    twin.remove_component()
            twin.set_tool_pose(driver.translation, _rot_to_quat_wxyz(driver.rotation))
        # the screwdriver's shank pushes the screw under the bit with its commanded force
        push = self.screwdriver.axial_force_n()
        if push > 0:
            screw = self._screw_under(twin, driver.translation)
            if screw is not None:
                # the reaction of a right-hand thread being turned: the product sees -T about z
                torque = -self.screwdriver.current_torque_nm()
                twin.apply_wrench_at(screw, (0.0, 0.0, -push), (0.0, 0.0, torque), frame="world")
                self._press_point = screw
        elif self._press_point is not None:
            twin.clear_wrench()
            self._press_point = None

    def _within_product(self, twin, tcp_world) -> bool:
        p = self._to_object(twin, tcp_world)
        verts = self.product.stages[self.stage].vertices
        lo, hi = verts.min(axis=0) - self.config.grasp_engage_m, verts.max(axis=0) + self.config.grasp_engage_m
        return bool(np.all(p >= lo) and np.all(p <= hi))

    def _screw_under(self, twin, tcp_world) -> Optional[np.ndarray]:
        best, best_d = None, self.config.press_engage_m
        for op in self.product.stages[self.stage].operations:
            if op.kind in (SCREW_REMOVAL, SCREW_TIGHTENING):
                p = twin.point_world(np.asarray(op.point, float))
                d = float(np.linalg.norm(np.asarray(p) - tcp_world))
                if d < best_d:
                    best, best_d = np.asarray(p), d
        return None if best is None else self._to_object(twin, best)

    @staticmethod
    def _to_object(twin, p_world) -> np.ndarray:
        pos, quat = twin.object_pose()
        from scipy.spatial.transform import Rotation
        w, x, y, z = quat
        return Rotation.from_quat([x, y, z, w]).inv().apply(np.asarray(p_world) - np.asarray(pos))

    def _grasp_target(self, twin, tcp_world) -> str:
        comp = self.stages[self.stage].component
        if comp is not None and twin.component_attached:
            p = np.asarray(twin.point_world(np.asarray(comp.grasp_point_obj, float)))
            if np.linalg.norm(p - tcp_world) < self.config.component_grasp_m:
                return "component"
        return "object"  # the fingers only close on something inside the product's box

    def _publish_support(self, twin: CellTwin) -> None:
        state = twin.support_state()
        lost, reason = bool(state.lost), state.reason
        # a hand-over (a repair): the Hand-E holds the product with every valve vented; it is
        # supported, by the arm, however far from the pads; once the fixture grips again the
        # product rests where it was put back, which is the new reference
        if twin.grasped == "object" and not any(twin.vacuum()):
            self._handed_over = True
        if self._handed_over:
            # gripped again: every hand whose vacuum the fixture switched on seals (a hand a repair
            # retracted stays vented and out of contact: waiting for its seal kept the reference of
            # the layout before the move, and the pads' new places read as a slip)
            vac = twin.vacuum()
            if twin.grasped != "object":
                self._handed_over = False
            elif any(vac) and all(s for s, v in zip(twin.sealed(), vac) if v):
                twin.reset_reference()
                self._handed_over = False
            else:
                lost, reason = False, "held by the gripper (hand-over)"
        with self._support_lock:
            self._support = {"ready": True, "stage": self.stage, "time_s": twin.time,
                             "wall_time_s": time.time(), "lost": lost, "reason": reason,
                             "sealed": [bool(s) for s in twin.sealed()], "lag_s": self.lag_s}
