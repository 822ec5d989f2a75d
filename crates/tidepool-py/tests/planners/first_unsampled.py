"""A test planner that runs both in-process and over the exec protocol.

`FirstUnsampled.choose` picks the first cell, in row-major order from the south-west
corner, that may be visited and would reveal something. Run as a script, it serves the
exec protocol on stdin/stdout, making each View with `tidepool.View.from_json`: the
same class then decides from the same View object as in-process.
"""

import json
import sys

import tidepool


class FirstUnsampled:
    """First visitable cell (row-major from the south-west) that reveals a new cell."""

    name = "first_unsampled"
    version = "1.0"

    def choose(self, view):
        for row in range(view.rows):
            for col in range(view.cols):
                if view.can_visit(col, row) and len(view.would_reveal(col, row)) > 0:
                    return (col, row)
        return view.position


def serve():
    planner = FirstUnsampled()
    for line in sys.stdin:
        msg = json.loads(line)
        if msg["type"] == "hello":
            hello = {"type": "hello", "name": planner.name, "version": planner.version}
            print(json.dumps(hello), flush=True)
            continue
        col, row = planner.choose(tidepool.View.from_json(line))
        print(json.dumps({"type": "waypoint", "col": int(col), "row": int(row)}), flush=True)


if __name__ == "__main__":
    serve()
