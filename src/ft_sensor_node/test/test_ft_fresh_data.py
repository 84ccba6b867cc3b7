"""Fresh force data only: backlog, honest stamps, the age bound and plausibility (no ROS).

The emulator's load is a ramp, so every frame's value says when it was sampled: a stamp can be
checked against the true sample time, not only against the read time.
"""
import time

import pytest

from ft_sensor_node import dynpick_protocol as proto
from ft_sensor_node.dynpick_driver import DynPickDriver, Sample
from ft_sensor_node.errors import ConfigError, DynPickTimeoutError
from ft_sensor_node.plausibility import PlausibilityFilter
from ft_sensor_node.sensor_loop import SensorLoop
from ft_sensor_node.serial_transport import SerialTransport
from ft_sensor_node.sim.dynpick_emulator import DynPickEmulator

SENS = (30.0, 31.0, 32.0, 1500.0, 1600.0, 1700.0)
F0, SLOPE = -150.0, 50.0        # Fz = F0 + SLOPE * t [N], t = s since the emulator started
BOUND_S = 0.1
HONEST_TOL_S = 0.005            # request mode: a stamp may be later than the sampling by the transit
STREAM_TOL_S = 0.015            # continuous: read time bounds the sampling, late by scheduling (GIL,
#                                 2 cores: the emulator runs in this process)


@pytest.fixture
def ramp_emu(tmp_path):
    e = DynPickEmulator(SENS, link_path=tmp_path / "dynpick").start()
    e.set_source(lambda t: (0.0, 0.0, F0 + SLOPE * t, 0.0, 0.0, 0.0))
    yield e
    e.stop()


def _true_time_ns(emu, sample):
    """Monotonic time [ns] at which the emulator sampled this frame (from the ramp's value)."""
    return int((emu._t0 + (sample.wrench[2] - F0) / SLOPE) * 1e9)


def _run_loop(emu, fault, *, rate_hz=50.0, continuous=False, before_s=0.5, after_s=1.2, **kw):
    got = []
    loop = SensorLoop(emu.port_path, rate_hz,
                      lambda s: got.append((s, time.monotonic_ns())),
                      continuous=continuous, clock=time.monotonic_ns, **kw).start()
    try:
        time.sleep(before_s)
        n_before = len(got)
        fault()
        time.sleep(after_s)
        return got, n_before, loop.status()
    finally:
        loop.stop()


def _assert_fresh_and_honest(emu, got, tol_s=HONEST_TOL_S):
    for s, delivered in got:
        age = (delivered - s.stamp_ns) / 1e9
        assert 0.0 <= age <= BOUND_S + 0.005, f"published {age:.3f} s old"
        late = (s.stamp_ns - _true_time_ns(emu, s)) / 1e9
        assert late <= tol_s, f"stamp {late:.3f} s after the sample was taken"


def test_request_mode_burst_is_drained_counted_and_never_published_stale(ramp_emu):
    got, n_before, st = _run_loop(ramp_emu, lambda: ramp_emu.hold(0.76))
    assert ramp_emu.stats.bursts == 1 and ramp_emu.stats.frames_held >= 8
    _assert_fresh_and_honest(ramp_emu, got)
    after = got[n_before:]
    assert len(after) >= 15                       # streaming again after the burst
    assert st.backlog_frames_discarded >= 5       # the late answers, drained and counted
    assert st.backlog_bytes_discarded >= 27 * st.backlog_frames_discarded
    assert st.input_backlog_bytes == 0            # nothing waits any more
    stamps = [s.stamp_ns for s, _ in got]
    assert stamps == sorted(stamps)


def test_driver_discards_what_waits_before_a_request(ramp_emu):
    d = DynPickDriver(SerialTransport(ramp_emu.port_path), clock=time.monotonic_ns)
    d.frame_timeout_s = 0.02
    try:
        d.connect()
        d.read_once()
        ramp_emu.hold(0.2)
        for _ in range(5):
            with pytest.raises(DynPickTimeoutError):
                d.read_once()
        time.sleep(0.25)                          # the burst now waits in the OS buffer
        s = d.read_once()
        assert d.stats.backlog_frames_discarded == 5
        assert d.stats.backlog_bytes_discarded == 5 * 27
        assert d.input_backlog_bytes == 5 * 27
        # the send time of the request: a little earlier than the sampling, never later
        assert -0.02 <= (s.stamp_ns - _true_time_ns(ramp_emu, s)) / 1e9 <= HONEST_TOL_S
    finally:
        d.close()


def test_continuous_burst_is_stamped_by_ticks_and_stale_frames_dropped(ramp_emu):
    ramp_emu.continuous_rate_hz = 500.0
    got, n_before, st = _run_loop(ramp_emu, lambda: ramp_emu.hold(0.5), continuous=True,
                                  continuous_rate_hz=500.0, after_s=1.0)
    assert st.continuous and ramp_emu.stats.bursts == 1
    _assert_fresh_and_honest(ramp_emu, got, STREAM_TOL_S)
    # the burst's older frames are stamped a period apart, not all "now"
    for s, _ in got[n_before:]:
        assert abs(s.stamp_ns - _true_time_ns(ramp_emu, s)) / 1e9 <= STREAM_TOL_S
    assert 150 <= st.samples_dropped_stale <= 250    # ~0.4 s of 500 Hz frames beyond the bound
    assert st.input_backlog_bytes < 27 * 20
    assert len(got) - n_before >= 250                # the fresh part of the burst, then streaming


def test_out_of_range_and_jumps_are_dropped_and_counted(tmp_path):
    load = (0.0, 0.0, -20.0, 0.0, 0.0, 0.0)
    emu = DynPickEmulator(SENS).start()
    emu.set_wrench(load[:3], load[3:])
    good = proto.wrench_to_counts(load, SENS)
    try:
        def faults():
            emu.replace_counts((0x4000,) + good[1:], 1)      # first hex digit 4: not 14-bit
            time.sleep(0.05)
            emu.replace_counts(good[:2] + (good[2] + 4000,) + good[3:], 1)   # +125 N for 5 ms
            time.sleep(0.05)
            emu.set_wrench((0, 0, 40.0), (0, 0, 0))          # a real 60 N step: kept
        got, _, st = _run_loop(emu, faults, rate_hz=200.0, before_s=0.2, after_s=0.3)
    finally:
        emu.stop()
    assert emu.stats.frames_replaced == 2
    assert st.samples_dropped_out_of_range == 1 and st.samples_dropped_jump == 1
    assert st.samples_dropped_implausible == 2
    assert st.steps_confirmed == 1
    fz = [s.wrench[2] for s, _ in got]
    assert all(abs(f - (-20.0)) < 0.1 or abs(f - 40.0) < 0.1 for f in fz)
    assert sum(abs(f - 40.0) < 0.1 for f in fz) >= 20


def _sample(t_s, fz, counts=None, tz=0.0):
    c = counts or proto.wrench_to_counts((0, 0, fz, 0, 0, tz), SENS)
    return Sample(int(t_s * 1e9), 0, c, (0.0, 0.0, fz, 0.0, 0.0, tz))


def test_plausibility_filter_spike_step_and_reset():
    f = PlausibilityFilter(max_force_rate_n_s=1000.0, max_torque_rate_nm_s=100.0)
    assert f.push(_sample(0.00, -20.0)) and f.push(_sample(0.01, -19.0))   # 100 N/s: fine
    assert f.push(_sample(0.02, 80.0)) == []                   # 100 N in 10 ms: held
    s = _sample(0.03, -19.5)
    assert f.push(s) == [s] and f.stats.jumps == 1             # back: the spike was corruption
    step = [_sample(0.04, 30.0), _sample(0.05, 30.2)]
    assert f.push(step[0]) == []
    assert f.push(step[1]) == step and f.stats.steps_confirmed == 1   # a real step: both out
    assert f.push(_sample(0.06, 30.1, tz=3.0)) == []           # torque jump 3 N·m in 10 ms
    f.reset()
    assert f.push(_sample(0.07, -100.0))                       # after a reset anything goes
    bad = _sample(0.08, -100.0, counts=(8192, 8192, 0xFFFF, 8192, 8192, 8192))
    assert f.push(bad) == [] and f.stats.out_of_range == 1
    with pytest.raises(ConfigError, match="max_force_rate_n_s"):
        PlausibilityFilter(max_force_rate_n_s=0.0)


def test_bad_age_bound_is_refused(ramp_emu):
    with pytest.raises(ConfigError, match="max_sample_age_s"):
        SensorLoop(ramp_emu.port_path, 50.0, lambda s: None, max_sample_age_s=-1.0)


def test_counts_in_range():
    assert proto.counts_in_range((0, 8192, proto.COUNT_MAX, 1, 2, 3))
    assert not proto.counts_in_range((0x4000, 8192, 8192, 8192, 8192, 8192))
