"""Flight log: the MCAP recorder (`reentry record`), its reader, the Rerun views.

- recorder.py  every topic of a session → MCAP (+ Foxglove well-known types) and Rerun
- reader.py    read_mcap(): decoded messages back, recovering files whose writer was killed
- views.py     the Rerun views, fed decoded messages (live and replay alike)
- layout.py    their layout (the blueprint); charts.py, limits.py, words.py: what they
               draw and say (the charts' coordinates, the limit lines, events and miss)
- foxglove.py  JSON Schemas and builders of foxglove.LocationFix / GeoJSON / Log
- upgrade.py   the schema upgrade table: old logs stay readable
- logtool.py   a log as one object (load); `reentry log info | export`
- replay.py    `reentry replay`: a log into Rerun (the views above) or back onto the bus
- resim.py     `reentry resim`: re-fly a log from its recorded inputs, compare bit for bit
- score.py     a flight's figures per segment between resets (miss, limits, reversals)
- report.py    `reentry report`: the debrief of logs as one HTML file; report_figures.py
               its matplotlib pictures
"""

from contract.messages import TERMINAL_EVENTS

# sim/event names that end an entry (the recorder stops after them and a short quiet)
END_EVENTS = frozenset(TERMINAL_EVENTS)
# sim/event names shown as warnings (Rerun TextLog level WARN, foxglove.Log WARNING)
WARN_EVENTS = frozenset(
    {
        "skip_out",
        "ground_impact",
        "timeout",
        "load_limit_start",
        "heat_limit_start",
        "control_rejected",
        "pilot_lost",
    }
)
