"""Writes the small example files of tests/it/io_files.rs (run once from this folder; the
Rust tests only read the output). A 4 x 3 grid at the paper's origin, 10 m apart,
coordinates printed with 10 decimals as in the original study's files."""

import json

LON_DEG_M, LAT_DEG_M = 92287.2080, 110923.9912
COLS, ROWS, SPACING, LON0, LAT0 = 4, 3, 10.0, -118.5, 34.086


def lonlat(col, row):
    return LON0 + col * SPACING / LON_DEG_M, LAT0 + row * SPACING / LAT_DEG_M


def row_text(col, row, value):
    lon, lat = lonlat(col, row)
    return f"{lon:.10f},{lat:.10f},{value}"


cells = [(i % COLS, i // COLS) for i in range(COLS * ROWS)]
values = [round(1.5 * i + 0.25, 2) for i in range(len(cells))]
header = ["Synthetic field in the original layout", "4 x 3 cells, 10 m apart", "Longitude,Latitude,Value"]
data = [row_text(c, r, v) for (c, r), v in zip(cells, values)]


def write(name, lines):
    with open(name, "w", newline="\n") as f:
        f.write("".join(line + "\n" for line in lines))


def with_line(line_no, text):
    """The good file with 1-based line `line_no` replaced by `text`."""
    lines = header + data
    return lines[: line_no - 1] + [text] + lines[line_no:]


write("field_4x3.csv", header + data)
write("field_missing_rows.csv", header + data[:5] + data[7:])  # data rows 5, 6 gone: line 9 wrong
write("field_non_number.csv", with_line(7, row_text(3, 0, "n/a")))
write("field_nan.csv", with_line(10, row_text(2, 1, "NaN")))
lon, lat = lonlat(0, 2)
write("field_off_grid.csv", with_line(12, f"{lon + 0.4 * SPACING / LON_DEG_M:.10f},{lat:.10f},7"))
write("field_two_line_header.csv", header[1:] + data)
write("field_numeric_header.csv", [header[0], "4,3,10", header[2]] + data)
write("field_extra_column.csv", with_line(8, row_text(0, 1, "4.75,1")))
write("field_empty.csv", [])
# Tidepool's own header declares the shape, so losing a whole latitude row is caught.
write("field_truncated.csv", ["Tidepool field", "cols=4,rows=3,spacing_m=10,lon0=-118.5,lat0=34.086",
                              "Longitude,Latitude,Value"] + data[:8])

samples = [(0, 2, 3.5), (1, 2, 4.0), (1, 1, 2.5), (1, 2, 4.5), (3, 0, 0.0)]
s_header = "Longitude,Latitude,Total Water Column (m)"
s_data = [row_text(c, r, v) for c, r, v in samples]
write("samples_4x3.csv", [s_header] + s_data)
write("samples_wrong_header.csv", ["Longitude,Latitude,Value"] + s_data)
write("samples_non_number.csv", [s_header, s_data[0], row_text(1, 2, "abc")] + s_data[2:])
write("samples_off_grid.csv", [s_header] + s_data[:2] + [row_text(4, 2, 1.0)] + s_data[3:])
write("samples_empty.csv", [])

grid = {"cols": COLS, "rows": ROWS, "spacing_m": SPACING, "lon0": LON0, "lat0": LAT0}
with open("field_4x3.json", "w") as f:
    json.dump({"grid": grid, "values": values}, f, indent=2)
bad = json.dumps({"grid": grid, "values": values}, indent=2).replace("7.75", '"7.75"')
with open("field_bad_value.json", "w") as f:
    f.write(bad)
with open("samples_4x3.json", "w") as f:
    json.dump([{"cell": {"col": c, "row": r}, "value": v} for c, r, v in samples], f, indent=2)
