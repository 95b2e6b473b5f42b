"""`cdsm status`'s joint_states rate: the publisher's, from the stamps, even when the shell
that listens is starved and hears the samples in bursts with gaps (as beside the SCHED_FIFO
graph on 2 cores)."""
from cdsm_ros.ctl_client import sample_rates

TICK_NS = 4_000_000


def test_a_starved_listener_still_reads_the_publishers_rate():
    # 250 Hz for 2 s; the listener wakes every 100 ms and finds only the newest 5 samples
    # (its keep-last 5 queue): 80 % of the samples dropped, each burst received at once
    samples = []
    for wake in range(1, 21):
        now = wake * 25 * TICK_NS
        samples += [(now - k * TICK_NS, now + 1000 * j) for j, k in enumerate(range(4, -1, -1))]
    rates = sample_rates(samples)
    assert abs(rates['rate_hz'] - 250.0) < 1e-9
    heard = (len(samples) - 1) / ((samples[-1][1] - samples[0][1]) * 1e-9)
    assert abs(rates['heard_hz'] - heard) < 1e-9 and rates['heard_hz'] < 60.0
    assert rates['samples'] == 100


def test_a_slower_publisher_reads_slower():
    samples = [(k * 2 * TICK_NS, k * 2 * TICK_NS + 300_000) for k in range(200)]   # 125 Hz
    assert abs(sample_rates(samples)['rate_hz'] - 125.0) < 1e-9
    assert abs(sample_rates(samples)['heard_hz'] - 125.0) < 1e-6


def test_too_few_samples_read_zero():
    assert sample_rates([(0, 0), (TICK_NS, TICK_NS)])['rate_hz'] == 0.0
