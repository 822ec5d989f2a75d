"""The same field on the paper's grid (41 x 21 cells of 10 m at 34.086 N): every value and
land cell kept, only the cells' size and place changed. Usage: relabel.py IN_DIR OUT_DIR.

The paper's metric and origin are SPEC.md's (92,287.2080 m per degree of longitude,
110,923.9912 m per degree of latitude, lon0 -118.5, lat0 34.086)."""
import json, os, shutil, sys

LON_DEG_M, LAT_DEG_M, LON0, LAT0, SPACING = 92287.2080, 110923.9912, -118.5, 34.086, 10.0

src, dst = sys.argv[1], sys.argv[2]
os.makedirs(dst, exist_ok=True)
for name in sorted(os.listdir(src)):
    if not name.endswith('.csv'):
        continue
    lines = open(os.path.join(src, name)).read().splitlines()
    head = dict(kv.split('=') for kv in lines[1].split(','))
    cols, rows = int(head['cols']), int(head['rows'])
    land = head.get('land')
    rows_out = []
    for i, line in enumerate(lines[3:]):
        c, r = i % cols, i // cols
        value = line.split(',')[2]
        lon = LON0 + c * SPACING / LON_DEG_M
        lat = LAT0 + r * SPACING / LAT_DEG_M
        rows_out.append(f"{lon!r},{lat!r},{value}")
    line2 = f"cols={cols},rows={rows},spacing_m=10,lon0={LON0},lat0={LAT0}"
    if land is not None:
        line2 += f",land={land}"
    with open(os.path.join(dst, name), 'w') as f:
        f.write('\n'.join([lines[0], line2, lines[2]] + rows_out) + '\n')
manifest = json.load(open(os.path.join(src, 'manifest.json')))
manifest['grid'] = {'cols': 41, 'rows': 21, 'spacing_m': 10.0, 'lon0': LON0, 'lat0': LAT0}
json.dump(manifest, open(os.path.join(dst, 'manifest.json'), 'w'), indent=2)
