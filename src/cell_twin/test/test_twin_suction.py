"""The suction rules on their own (cell_twin.suction): the break criteria and their precedence, and
when a pad is close enough to seal. The twin's tests cover them in the physics."""
import numpy as np
import pytest

from cell_twin import HandSpec
from cell_twin.suction import SEAL_MAX_PENETRATION_M, seal_overload, seal_weld

# one SGB20-like hand: F_suc 23 N, T_suc 0.11 N*m, r_suc 10 mm, mu 0.6
PAR = dict(f_suc=np.array([23.0]), t_suc=np.array([0.11]), r_suc=np.array([0.01]), mu=np.array([0.6]))


@pytest.mark.parametrize("wrench, reason", [
    ((0, 0, 5.0, 0, 0, 0), None),                          # pressed: holds
    ((0, 0, -23.5, 0, 0, 0), "tension"),                   # -Fn > F_suc
    ((17.0, 0, 5.0, 0, 0, 0), "shear"),                    # 17 > 0.6 (5 + 23) = 16.8
    ((0, 0, 0.0, 0, 0, 0.12), "torsion"),                  # |Mz| > T_suc
    ((0, 0, 0.0, 0.2, 0.2, 0), "peel"),                    # |Mxy| 0.28 > (0 + 23) 0.01
    ((30.0, 0, -24.0, 0, 0, 0.5), "tension"),              # tension comes first
])
def test_seal_overload_names_the_first_exceeded_limit(wrench, reason):
    assert seal_overload(np.array([wrench], float), **PAR) == [reason]


def test_peel_is_judged_only_when_enabled():
    w = np.array([[0, 0, 0.0, 0.2, 0.2, 0]])
    assert seal_overload(w, **PAR, peel=False) == [None]


def test_a_pad_seals_within_the_gap_and_not_pressed_too_deep():
    hand = HandSpec.from_model(0, "SGB20", (0.0, 0.0, 0.0))
    eye = np.eye(3)

    def weld(pad_z):
        return seal_weld(np.zeros(3), eye, np.array([0.0, 0.0, pad_z]), eye, 0.0, hand,
                         seal_gap_m=0.001, patch_margin_m=0.01)

    assert weld(-0.0005) is not None                       # 0.5 mm below the surface
    assert weld(-0.0015) is None                           # beyond the 1 mm seal gap
    assert weld(0.9 * SEAL_MAX_PENETRATION_M) is not None
    assert weld(1.1 * SEAL_MAX_PENETRATION_M) is None      # pressed in too deep: yields first
    anchor, relpos, relquat = weld(-0.0005)
    assert anchor == pytest.approx([0.0, 0.0, 0.0]) and relpos == pytest.approx([0.0, 0.0, 0.0005])
    assert relquat == pytest.approx([1.0, 0.0, 0.0, 0.0])
