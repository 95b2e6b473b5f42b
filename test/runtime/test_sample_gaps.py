"""SampleGaps: the samples of the hardware's grid a reader never received, from the stamps it did."""
from cdsm_core.runtime.loop_stats import SampleGaps

PERIOD = 0.004
T0 = 1_700_000_000_123_456_789      # a wall-clock stamp, as the hardware sends


def stamps(ticks):
    return [T0 + round(k * PERIOD * 1e9) for k in ticks]


def test_a_burst_kept_by_a_short_queue_counts_what_it_lost():
    # ticks 0-9 received, a stall, then the newest 5 of a 15-sample burst (ticks 10-24)
    received = list(range(10)) + list(range(20, 25)) + [25, 26]
    gaps = SampleGaps(PERIOD)
    seen = [gaps.see(s) for s in stamps(received)]
    assert gaps.missed == 10
    assert seen[10] == 10 and sum(seen) == 10


def test_jitter_in_the_stamps_is_not_loss_and_repeats_count_nothing():
    gaps = SampleGaps(PERIOD)
    # each stamp off its tick by up to 1.2 ms (an off-grid writer), one repeated, one late
    jittered = [T0, T0 + 5_200_000, T0 + 8_000_000, T0 + 8_000_000, T0 + 4_000_000, T0 + 11_000_000]
    for s in jittered:
        gaps.see(s)
    assert gaps.missed == 0


def test_restart_forgets_the_last_stamp():
    gaps = SampleGaps(PERIOD)
    gaps.see(stamps([0])[0])
    gaps.restart()                      # e.g. deactivated for a while: not a loss
    gaps.see(stamps([500])[0])
    assert gaps.missed == 0
    gaps.see(stamps([503])[0])
    assert gaps.missed == 2
