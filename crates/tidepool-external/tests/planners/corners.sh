#!/bin/sh
# A planner for Tidepool's exec protocol in POSIX sh and awk: from wherever the vehicle is,
# the grid's corner diagonally opposite (west <-> east, south <-> north).
while IFS= read -r line; do
  case "$line" in
    *'"type":"hello"'*) echo '{"type":"hello","name":"corners","version":"1"}' ;;
    *) echo "$line" | awk '{
         match($0, /"cols":[0-9]+/); cols = substr($0, RSTART + 7, RLENGTH - 7)
         match($0, /"rows":[0-9]+/); rows = substr($0, RSTART + 7, RLENGTH - 7)
         match($0, /"position":\[[0-9]+,[0-9]+\]/)
         split(substr($0, RSTART + 12, RLENGTH - 13), p, ",")
         col = (p[1] < cols / 2) ? cols - 1 : 0
         row = (p[2] < rows / 2) ? rows - 1 : 0
         printf "{\"type\":\"waypoint\",\"col\":%d,\"row\":%d}\n", col, row
       }' ;;
  esac
done
