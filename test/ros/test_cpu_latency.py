"""The CPU latency request a real-time node holds (cdsm_ros.realtime.hold_cpu_latency)."""
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from cdsm_ros import realtime

ROOT = Path(__file__).resolve().parents[2]


def _current() -> int:
    with open(realtime.CPU_DMA_LATENCY, 'rb') as f:
        return struct.unpack('i', f.read(4))[0]


class Log:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


@pytest.fixture
def fresh(monkeypatch):
    monkeypatch.setattr(realtime, '_CPU_LATENCY', [])


def test_the_request_is_zero_microseconds_and_made_once(fresh, tmp_path):
    target = tmp_path / 'latency'
    target.write_bytes(b'')
    assert realtime.hold_cpu_latency(Log(), str(target)) == 'CPU idle states off'
    assert realtime.hold_cpu_latency(Log(), str(target)) == 'CPU idle states off'
    assert target.read_bytes() == struct.pack('i', 0)        # one request, written once
    os.close(realtime._CPU_LATENCY[0])


def test_without_the_device_it_warns_and_holds_nothing(fresh, tmp_path):
    log = Log()
    assert realtime.hold_cpu_latency(log, str(tmp_path / 'missing')) == ''
    assert realtime._CPU_LATENCY == [] and 'CPU idle states left on' in log.lines[0]


@pytest.mark.skipif(not os.access(realtime.CPU_DMA_LATENCY, os.R_OK | os.W_OK), reason='needs /dev/cpu_dma_latency')
def test_the_kernel_holds_it_while_the_process_lives_and_drops_it_when_killed():
    before = _current()
    if before == 0:
        pytest.skip('another process holds a 0 us request already')
    child = subprocess.Popen([sys.executable, '-c', 'import sys, time\nfrom cdsm_ros.realtime import hold_cpu_latency\n'
                              'print(hold_cpu_latency(), flush=True)\nsys.stdin.read()'],
                             cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == 'CPU idle states off'
        assert _current() == 0
    finally:
        child.kill()
        child.wait()
    assert _current() == before
