"""A planner for Tidepool's exec protocol (docs: crates/tidepool-external/src/protocol.rs):
each waypoint is the first cell, in row-major order from the south-west corner, that is
neither sampled, nor land, nor the vehicle's position. Standard library only."""
import json
import sys

for line in sys.stdin:
    msg = json.loads(line)
    if msg["type"] == "hello":
        hello = {"type": "hello", "name": "first_unsampled", "version": "1.0",
                 "options": {"order": "row-major"}}
        print(json.dumps(hello), flush=True)
        continue
    cols, rows = msg["grid"]["cols"], msg["grid"]["rows"]
    taken = {(c, r) for c, r, _ in msg["samples"]}
    taken |= {tuple(c) for c in (msg["land"] or [])}
    taken.add(tuple(msg["position"]))
    cell = next((c, r) for r in range(rows) for c in range(cols) if (c, r) not in taken)
    print(json.dumps({"type": "waypoint", "col": cell[0], "row": cell[1]}), flush=True)
