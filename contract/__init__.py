"""The wire contract, the bottom layer: it imports nothing else of ours.

- messages.py  every message on the bus: topics, fields with units and bounds,
               the schema version, encode / decode, and the lockstep rules
- bus.py       zenoh configuration (peer mode on loopback by default), the sim's
               liveliness watch, the sim/scenario query, the bus options of a node
- health.py    what a node refused, counted, and its node/status publisher
- sessions.py  session files: where a running session's nodes listen
- node.py      the node skeleton: `with Node(config) as node:`
"""
