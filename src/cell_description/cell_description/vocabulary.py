"""The cell's shared words: operation kinds, trial kinds and the 11 directional-load tests.

Every package names these things the same way by importing them from here: the product format
(operation ``type``), the sequencer (``RunOperation.kind``, ``TrialMarker.kind`` / ``name``), the
arm bridge (which motion a test is), the twin (which way its tool moves) and the analysis (which
resistance a test gives). Plain Python, no ROS.

Operation kinds
    A product's operations (``product.yaml`` ``type``): :data:`SCREW_REMOVAL`,
    :data:`SCREW_TIGHTENING`, :data:`COMPONENT_REMOVAL`. What the arm runs
    (``fixture_msgs/action/RunOperation`` ``kind``): :data:`ARM_OPERATION_KINDS`, with
    :data:`ARM_KIND` mapping a product operation to it. How a trial is marked
    (``fixture_msgs/msg/TrialMarker``): ``kind`` one of :data:`TRIAL_KINDS`; a screw trial's
    ``name`` is :data:`SCREW_MARKER` of its operation, a component removal's the operation's name
    (``dis-1`` ..), a directional trial's the test's name.

The directional-load tests and their ONE axis convention
    The paper's 11 tests (Fig. ``fig:exp33``; DESIGN.md "Cell geometry"): the end effector, gripping
    the object, moves at a fixed rate in one direction until stable support is lost. Names are
    ``<axis>-<p|n>``: ``x``, ``y``, ``z`` translate the TCP along the object frame's axes (both ways
    for x and y, z up only: ``z-n`` would only compress the balloon hands and their linear
    modules); ``a``, ``b``, ``c`` rotate the tool about an axis through the TCP, both ways, with

        a (KUKA A) = rotation about z,   b (KUKA B) = rotation about y,   c (KUKA C) = rotation about x,

    of the object frame (z up, screw axes along +z), positive by the right-hand rule: ``a-p`` turns
    counter-clockwise seen from above. This is the convention of KUKA's controllers (an orientation
    is A, B, C = rotations about Z, Y, X, the order the iiwa's Sunrise/KRL frames and its pendant
    show), so an operator who jogs the arm by A, B, C reads the test names the way the arm moves;
    it is also what the bridge's motion primitive and the twin already did. (A table that took
    a, b, c as rotations about x, y, z, the sequencer's before this table existed, contradicts the
    controller for a and c.) :data:`DIRECTIONAL_TESTS` holds the 11 tests in the paper's table
    order; :attr:`DirectionalTest.unit` is the object-frame unit vector of the translation, or of
    the rotation axis, signed.

Example:
    >>> from cell_description.vocabulary import directional_test
    >>> t = directional_test("a-p")
    >>> t.kind, t.axis, t.unit
    ('rotation', 'z', (0.0, 0.0, 1.0))
    >>> directional_test("c-n").unit
    (-1.0, 0.0, 0.0)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from .errors import VocabularyError

# ------------------------------------------------------------------------------ operation kinds
#: A product's operation types (``product.yaml`` ``stages[].operations[].type``).
SCREW_REMOVAL = "screw_removal"
SCREW_TIGHTENING = "screw_tightening"
COMPONENT_REMOVAL = "component_removal"
PRODUCT_OPERATION_TYPES: Tuple[str, ...] = (SCREW_REMOVAL, SCREW_TIGHTENING, COMPONENT_REMOVAL)

#: What the arm runs (``RunOperation.kind``).
ARM_SCREW_REMOVAL = "screw_removal"
ARM_TIGHTENING = "tightening"
ARM_COMPONENT_REMOVAL = "component_removal"
ARM_DIRECTIONAL = "directional"
#: The arm's share of a layout repair (the product handed over to the Hand-E while the fixture
#: reconfigures, README "Repairing the layout"): close on the product where it lies, move it
#: along a direction (lift clear of the pads), lower it until the fixture takes it, let go.
ARM_PRODUCT_HOLD = "product_hold"
ARM_PRODUCT_LIFT = "product_lift"
ARM_PRODUCT_PLACE = "product_place"
ARM_PRODUCT_RELEASE = "product_release"
ARM_HANDLING_KINDS: Tuple[str, ...] = (ARM_PRODUCT_HOLD, ARM_PRODUCT_LIFT, ARM_PRODUCT_PLACE, ARM_PRODUCT_RELEASE)
ARM_OPERATION_KINDS: Tuple[str, ...] = (ARM_SCREW_REMOVAL, ARM_TIGHTENING, ARM_COMPONENT_REMOVAL,
                                        ARM_DIRECTIONAL) + ARM_HANDLING_KINDS
#: product operation type -> ``RunOperation.kind``
ARM_KIND: Dict[str, str] = {SCREW_REMOVAL: ARM_SCREW_REMOVAL, SCREW_TIGHTENING: ARM_TIGHTENING,
                            COMPONENT_REMOVAL: ARM_COMPONENT_REMOVAL}

#: ``TrialMarker.kind``.
TRIAL_OPERATION = "operation"
TRIAL_DIRECTIONAL = "directional"
TRIAL_KINDS: Tuple[str, ...] = (TRIAL_OPERATION, TRIAL_DIRECTIONAL)
#: ``TrialMarker.name`` of a screw trial, by product operation type (trial index = screw location).
SCREW_MARKER: Dict[str, str] = {SCREW_REMOVAL: "removal", SCREW_TIGHTENING: "tightening"}

# ------------------------------------------------------------------------------ directional tests
TRANSLATION = "translation"
ROTATION = "rotation"
_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
#: rotation letter -> the object axis it turns about (KUKA A, B, C; see the module docstring)
ROTATION_AXES: Dict[str, str] = {"a": "z", "b": "y", "c": "x"}
#: tests that do not exist, and why
EXCLUDED: Dict[str, str] = {"z-n": "it only compresses the balloon hands and their linear modules"}


@dataclass(frozen=True)
class DirectionalTest:
    """One directional-load test.

    Attributes:
        name: ``x-p`` .. ``c-n`` (what TrialMarker and RunOperation carry).
        kind: :data:`TRANSLATION` or :data:`ROTATION`.
        axis: the object-frame axis (``"x"``, ``"y"``, ``"z"``) moved along or turned about.
        sign: +1 for ``-p``, -1 for ``-n``.
    """

    name: str
    kind: str
    axis: str
    sign: int

    @property
    def axis_index(self) -> int:
        """0, 1, 2 for x, y, z."""
        return _AXIS_INDEX[self.axis]

    @property
    def unit(self) -> Tuple[float, float, float]:
        """Signed unit vector, object frame: the translation's direction, or the rotation's axis
        (right-hand rule)."""
        v = [0.0, 0.0, 0.0]
        v[self.axis_index] = float(self.sign)
        return (v[0], v[1], v[2])

    @property
    def resistance(self) -> str:
        """The response resultant that measures the fixture's resistance to this test: ``"F"``
        (|ΔF|, N) for a translation, ``"M"`` (|ΔM|, N·m) for a rotation (paper Eq.
        ``empirical_operational_margin``)."""
        return "F" if self.kind == TRANSLATION else "M"


def _table() -> Tuple[DirectionalTest, ...]:
    tests = []
    for letter in ("x", "y", "z"):
        for suffix, sign in (("p", 1), ("n", -1)):
            name = f"{letter}-{suffix}"
            if name not in EXCLUDED:
                tests.append(DirectionalTest(name, TRANSLATION, letter, sign))
    for letter in ("a", "b", "c"):
        for suffix, sign in (("p", 1), ("n", -1)):
            tests.append(DirectionalTest(f"{letter}-{suffix}", ROTATION, ROTATION_AXES[letter], sign))
    return tuple(tests)


#: The 11 tests, in the paper's table order (x-p x-n y-p y-n z-p a-p a-n b-p b-n c-p c-n).
DIRECTIONAL_TESTS: Tuple[DirectionalTest, ...] = _table()
#: Their names, in table order.
DIRECTIONS: Tuple[str, ...] = tuple(t.name for t in DIRECTIONAL_TESTS)
#: The translational ones (x, y, z).
TRANSLATIONAL: Tuple[str, ...] = tuple(t.name for t in DIRECTIONAL_TESTS if t.kind == TRANSLATION)
#: The rotational ones (a, b, c).
ROTATIONAL: Tuple[str, ...] = tuple(t.name for t in DIRECTIONAL_TESTS if t.kind == ROTATION)
_BY_NAME: Dict[str, DirectionalTest] = {t.name: t for t in DIRECTIONAL_TESTS}


def directional_test(name: str) -> DirectionalTest:
    """The test called ``name`` (case and surrounding blanks ignored).

    Raises:
        VocabularyError: for ``z-n`` (excluded, with the reason) or any other unknown name.
    """
    code = str(name).strip().lower()
    if code in EXCLUDED:
        raise VocabularyError(f"direction {code} is excluded: {EXCLUDED[code]}")
    try:
        return _BY_NAME[code]
    except KeyError:
        raise VocabularyError(f"unknown directional test {name!r}; expected one of {list(DIRECTIONS)}") from None


def motion_kind(name: str) -> Optional[str]:
    """:data:`TRANSLATION` for a name starting with x, y or z, :data:`ROTATION` for a, b or c,
    else None: how a direction name outside the table (a typed-in ``x-n``) is still classed."""
    letter = str(name).split("-", 1)[0].strip().lower()
    if letter in _AXIS_INDEX:
        return TRANSLATION
    if letter in ROTATION_AXES:
        return ROTATION
    return None
