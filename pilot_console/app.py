"""The pilot console: a textual App over a ConsoleLink (thin: the drawing is
display.py, the keys' effects actions.py, the command controls.py, the bus link.py).

It redraws at a bounded rate (15 Hz) from the link's latest messages, and
only when something changed; textual repaints only the lines that differ,
so nothing flickers. At 80 × 24 the map is 44 × 17 cells; a bigger terminal
gives the map the room. `reentry console` (pilot_console/cli.py) and
`reentry fly` (reentry/fly.py) run it.
"""

from __future__ import annotations

import asyncio
import signal

from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Static

from pilot_console import display as D
from pilot_console.actions import Actions

LEGEND = (
    "↑↓ α ±0.5°  ←→ σ ±2°  (shift: ×5; hold: repeats)  r reverse σ  j jettison",
    "a autopilot on/off  p pause  R reset  t take control  h hand over  q quit",
)


def _text(lines) -> Text:
    t = Text(no_wrap=True, overflow="crop")
    for n, line in enumerate(lines):
        if n:
            t.append("\n")
        for seg, style in line:
            t.append(seg, style=D.STYLES.get(style, style))
    return t


class _DroppedAfterHangup:
    """The terminal as textual's output thread writes to it: once a write fails (EIO:
    the terminal hung up) the rest are dropped. Otherwise that thread dies on the first
    failed write, its bounded queue fills, and the next write or the shutdown blocks on
    it for ever (seen: `reentry fly` wedged in `WriterThread.stop` after a hang-up, its
    nodes left running)."""

    def __init__(self, f):
        self._f = f
        self.lost = False

    def write(self, text):
        if not self.lost:
            try:
                return self._f.write(text)
            except OSError:
                self.lost = True
        return len(text)

    def flush(self):
        if not self.lost:
            try:
                self._f.flush()
            except OSError:
                self.lost = True

    def __getattr__(self, name):
        return getattr(self._f, name)


def _hangup_safe(driver_class):
    """textual's Linux driver, its output through `_DroppedAfterHangup`; others as they are."""
    try:
        from textual.drivers.linux_driver import LinuxDriver
    except ImportError:
        return driver_class
    if not issubclass(driver_class, LinuxDriver):
        return driver_class

    class HangupSafeDriver(driver_class):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._file = _DroppedAfterHangup(self._file)

    return HangupSafeDriver


class ConsoleApp(App):
    CSS = """
    Screen { layout: vertical; }
    #header { height: 1; background: $panel; }
    #body { height: 1fr; }
    #left { width: 1fr; }
    #map { height: 1fr; }
    #caption { height: 2; color: $text-muted; }
    #instruments { width: 36; height: 1fr; padding-left: 1; }
    #warnings { height: 3; }
    #legend { height: 2; color: $text-muted; }
    """
    BINDINGS = [
        Binding("up", "alpha(1)", show=False),
        Binding("down", "alpha(-1)", show=False),
        Binding("shift+up", "alpha(5)", show=False),
        Binding("shift+down", "alpha(-5)", show=False),
        Binding("right", "bank(1)", show=False),
        Binding("left", "bank(-1)", show=False),
        Binding("shift+right", "bank(5)", show=False),
        Binding("shift+left", "bank(-5)", show=False),
        Binding("r", "reverse", show=False),
        Binding("j", "jettison", show=False),
        Binding("a", "autopilot", show=False),
        Binding("t", "take", show=False),
        Binding("h", "hand_over", show=False),
        Binding("p", "pause", show=False),
        Binding("space", "pause", show=False),
        Binding("R", "reset", show=False),
        Binding("q", "quit", show=False, priority=True),
        Binding("ctrl+c", "quit", show=False, priority=True),
    ]
    REDRAW_HZ = 15.0

    def __init__(self, link, title: str = "", joystick=None, exit_signals: tuple = ()):
        super().__init__()
        self.link = link
        self.actions = Actions(link)
        self.title_text = title
        self.joystick = joystick
        self.exit_signals = tuple(exit_signals)
        self._exit_requested = False
        self._drawn = None
        self._shown: dict[str, Text] = {}

    def get_driver_class(self):
        return _hangup_safe(super().get_driver_class())

    def run_until_signalled(self):
        """`run()`, quitting as on q when one of `exit_signals` arrives (a hang-up: the
        terminal closed; a kill). The signal is taken by the event loop
        (`loop.add_signal_handler`), so `exit()` runs as a loop callback and not inside
        a raw handler between two bytecodes of whatever the main thread was doing.
        (What wedged `reentry fly` after a hang-up was textual's dead output thread:
        see `_DroppedAfterHangup`.)"""

        def early(*_):
            self._exit_requested = True  # before the loop runs: on_mount acts on it

        for sig in self.exit_signals:
            signal.signal(sig, early)
        try:
            return self.run()
        finally:
            # the loop is closed (its handlers gone): what is left is the caller's
            # shutdown, which is what a second hang-up or kill would ask for anyway
            for sig in self.exit_signals:
                signal.signal(sig, signal.SIG_IGN)

    def compose(self) -> ComposeResult:
        yield Static(id="header")
        with Horizontal(id="body"):
            with Vertical(id="left"):
                yield Static(id="map")
                yield Static(id="caption")
            yield Static(id="instruments")
        yield Static(id="warnings")
        yield Static("\n".join(LEGEND), id="legend")

    def on_mount(self) -> None:
        loop = asyncio.get_running_loop()
        for sig in self.exit_signals:
            loop.add_signal_handler(sig, self.exit)
        if self._exit_requested:
            self.exit()
        self.set_interval(1.0 / self.REDRAW_HZ, self.redraw)
        self.redraw()

    # -- drawing ---------------------------------------------------------------
    def redraw(self) -> None:
        if self.joystick is not None:
            da, db, buttons = self.joystick.poll(1.0 / self.REDRAW_HZ)
            if (da or db) and self.link.holds:
                self.actions.move(da, db)
            for b in buttons:
                {"reverse": self.action_reverse, "jettison": self.action_jettison}[b]()
        snap = self.link.snapshot()
        m = self.query_one("#map")
        size = (m.size.width, m.size.height)
        key = (snap["version"], size, snap["note"], self.link.holds)
        if key == self._drawn:
            return
        self._drawn = key
        st, lim = snap["state"], snap["limits"]
        radius = lim.radius_m
        if size[0] > 0 and size[1] > 0:
            view = D.footprint_cells(
                snap["footprint"], st, size[0], size[1], radius, snap["command"]
            )
            self._show("map", _text(view.cells.rows()))
            self._show("caption", Text(view.caption or " "))
        iw = self.query_one("#instruments").size.width or 34
        self._show(
            "instruments",
            _text(
                D.instrument_lines(
                    st, lim, snap["command"], snap["load_time"], snap["status"], width=iw
                )
            ),
        )
        sit = D.Situation.of(snap, self.link)
        warn = D.warnings(sit, lim)[:3]
        self._show("warnings", _text([[(f" {t} ", lvl)] for lvl, t in warn]))
        name_of = D.role_of(self.link)
        role = (name_of, {"PILOT": "ok", "AUTOPILOT": "info", "OBSERVER": "caution"}[name_of])
        name = snap["info"].name if snap["info"] is not None else "…"
        self._show(
            "header",
            _text(
                [
                    [
                        (" REENTRY ", "value"),
                        (f"{name} ", ""),
                        (f"session {self.link.session} ", "dim"),
                        (f" {role[0]} ", role[1]),
                        (f" {self.link.pilot_id} ", "dim"),
                        (f" {self.title_text}", "dim"),
                    ]
                ]
            ),
        )

    def _show(self, widget: str, text: Text) -> None:
        """Update a widget only if its text changed (an unchanged widget costs nothing)."""
        if self._shown.get(widget) != text:
            self._shown[widget] = text
            self.query_one(f"#{widget}").update(text, layout=False)

    # -- keys ------------------------------------------------------------------
    def _say(self, note: str) -> None:
        """The console's last word to the pilot (a refusal from the sim replaces it)."""
        self.link.tell(note)
        self.redraw()

    def action_alpha(self, steps: int) -> None:
        self._say(self.actions.alpha(steps))

    def action_bank(self, steps: int) -> None:
        self._say(self.actions.bank(steps))

    def action_reverse(self) -> None:
        self._say(self.actions.reverse())

    def action_jettison(self) -> None:
        self._say(self.actions.jettison())

    def action_autopilot(self) -> None:
        self._say(self.actions.autopilot())

    def action_take(self) -> None:
        self._say(self.actions.take())

    def action_hand_over(self) -> None:
        self._say(self.actions.hand_over())

    def action_pause(self) -> None:
        self._say(self.actions.pause())

    def action_reset(self) -> None:
        self._say(self.actions.reset())

    async def action_quit(self) -> None:
        self.exit()
