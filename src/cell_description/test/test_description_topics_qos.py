"""Topic names (plain strings, relative) and the QoS profiles (the one module that imports rclpy)."""
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from cell_description import topics
from cell_description.qos import LATCHED, PER_STAGE, best_effort, latched, reliable


def test_names_are_relative_except_diagnostics_and_unique():
    names = {k: getattr(topics, k) for k in dir(topics) if k.isupper()}
    assert len(set(names.values())) == len(names)
    assert all(not n.startswith("/") for k, n in names.items() if k != "DIAGNOSTICS")
    assert topics.DIAGNOSTICS == "/diagnostics"
    # the documented absolute names (README, DESIGN.md "Contracts")
    assert topics.absolute(topics.FT_WRENCH) == "/ft_sensor/wrench"
    assert topics.absolute(topics.CELL_TRIAL) == "/cell/trial"
    assert topics.absolute(topics.FIXTURE_LAYOUT) == "/fixture/layout"
    assert topics.absolute(topics.DIAGNOSTICS) == "/diagnostics"


def test_profiles():
    assert (LATCHED.depth, LATCHED.reliability, LATCHED.durability) == \
        (1, ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert latched(10).depth == 10 and latched(10).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert (reliable(100).depth, reliable().reliability, reliable().durability) == \
        (100, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    assert best_effort().reliability == ReliabilityPolicy.BEST_EFFORT
    # every stage's payload estimate stays for a late subscriber
    assert (PER_STAGE.depth, PER_STAGE.durability) == (64, DurabilityPolicy.TRANSIENT_LOCAL)
