"""The console's terminal output survives a hang-up (pilot_console.app)."""

import errno
import threading

from textual.drivers._writer_thread import WriterThread

from pilot_console.app import ConsoleApp, _DroppedAfterHangup


class _HungUp:
    """A terminal that has gone away: every write and flush fails with EIO."""

    def __init__(self):
        self.writes = 0

    def write(self, text):
        self.writes += 1
        raise OSError(errno.EIO, "Input/output error")

    def flush(self):
        raise OSError(errno.EIO, "Input/output error")

    def fileno(self):
        return 2


def test_writes_after_a_hangup_are_dropped_and_the_writer_thread_stops():
    """textual's writer thread on a hung-up terminal: bare, it dies on the first write
    and `stop()` then blocks on its full queue (what wedged `reentry fly`); through
    `_DroppedAfterHangup` it drops the writes and stops at once."""
    out = _DroppedAfterHangup(_HungUp())
    w = WriterThread(out)
    w.start()
    for _ in range(100):  # more than the writer's queue holds (30)
        w.write("frame")
    t = threading.Thread(target=w.stop, daemon=True)
    t.start()
    t.join(5.0)
    assert not t.is_alive() and not w.is_alive()
    assert out.lost and out._f.writes == 1  # one failed write, the rest dropped
    assert out.fileno() == 2  # the rest passes through


def test_the_console_uses_the_hangup_safe_driver():
    cls = ConsoleApp.get_driver_class(ConsoleApp.__new__(ConsoleApp))
    from textual.drivers.linux_driver import LinuxDriver

    assert issubclass(cls, LinuxDriver) and cls is not LinuxDriver
