"""The exec protocol's cheapest planner, for the overhead bench: answers every view with the
south-west corner, reading each line but parsing only the hello (so that what is timed is
the pipe and Tidepool's side). With --parse it also parses each view as a planner must."""
import json
import sys

parse = "--parse" in sys.argv
for line in sys.stdin:
    if line.startswith('{"type":"hello"'):
        print(json.dumps({"type": "hello", "name": "answer_only"}), flush=True)
        continue
    if parse:
        json.loads(line)
    print('{"type":"waypoint","col":0,"row":0}', flush=True)
