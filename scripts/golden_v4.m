## golden_v4.m -- golden outputs of griddata(..., "v4") for crates/tidepool-core/tests/it/v4_golden.rs.
##
## Run from the repository root with GNU Octave 7.3:
##   octave-cli -q scripts/golden_v4.m
## Writes crates/tidepool-core/tests/data/v4_golden.json.
##
## Grid: the paper's 41 x 21 cells, 10 m spacing; cell k (0-based) is col = mod(k, 41),
## row = floor(k / 41); metres x = 10 col, y = 10 row; degrees
## lon = -118.5 + x / 92287.2080, lat = 34.086 + y / 110923.9912 (as Grid::coords).
## Queries: all 861 cells in that order. Sample cells: a partial Fisher-Yates shuffle driven
## by a 32-bit LCG written out here, so the cases do not depend on Octave's rand.
## Values: a smooth formula of (col, row), the same in both frames.
## Reals are written as JSON strings of "%.17g": serde_json's default number parser can be
## one ulp off, and the test checks the coordinates bit for bit (str::parse is exact).
##
## Duplicates: Octave 7.3's griddata does NOT merge duplicate points for "v4" (it solves the
## singular system as is, with a warning or silently). MATLAB's griddata averages the values
## of duplicate (x, y) points before interpolating (mergepoints2D). The duplicates cases
## therefore merge here, BEFORE calling griddata: exact equality of the coordinates, mean of
## the values, merged points kept in order of first occurrence. The JSON holds the raw
## (unmerged) samples, so the Rust side must do the merging itself.

1;

function [idx, state] = pick_cells (n, state)
  ## First n entries of a Fisher-Yates shuffle of 0:860 (0-based cell indices).
  perm = 0:860;
  idx = zeros (1, n);
  for k = 1:n
    state = mod (state * 69069 + 1, 4294967296);   # exact in doubles (< 2^53)
    j = k + mod (floor (state / 65536), 862 - k);  # uniform-ish in k..861
    t = perm(k); perm(k) = perm(j); perm(j) = t;
    idx(k) = perm(k);
  endfor
endfunction

function v = field_value (col, row)
  v = sin (0.19 * col + 0.4) .* cos (0.27 * row - 0.3) ...
      + 0.4 * exp (-((col - 28).^2 + (row - 6).^2) / 60);
endfunction

function [x, y] = coords (col, row, frame)
  x = 10 * col;
  y = 10 * row;
  if (strcmp (frame, "deg"))
    x = -118.5 + x / 92287.2080;
    y = 34.086 + y / 110923.9912;
  endif
endfunction

function [ux, uy, uv] = merge_exact (x, y, v)
  ## MATLAB's duplicate handling: mean of the values at identical (x, y).
  ux = []; uy = []; uv = []; cnt = [];
  for i = 1:numel (x)
    j = find (ux == x(i) & uy == y(i), 1);
    if (isempty (j))
      ux(end+1) = x(i); uy(end+1) = y(i); uv(end+1) = v(i); cnt(end+1) = 1;
    else
      uv(j) += v(i); cnt(j) += 1;
    endif
  endfor
  uv = uv ./ cnt;
endfunction

function s = jnum (a)
  s = strjoin (arrayfun (@(t) sprintf ("\"%.17g\"", t), a(:)', "UniformOutput", false), ",");
endfunction

function s = jcase (name, frame, col, row, v, expected, merged_n)
  [x, y] = coords (col, row, frame);
  cells = strjoin (arrayfun (@(c, r) sprintf ("[%d,%d]", c, r), col, row,
                             "UniformOutput", false), ",");
  pts = strjoin (arrayfun (@(a, b) sprintf ("[\"%.17g\",\"%.17g\"]", a, b), x, y,
                           "UniformOutput", false), ",");
  s = sprintf (["{\"name\":\"%s\",\"frame\":\"%s\",\"n\":%d,\"merged_n\":%d,\n", ...
                "\"cells\":[%s],\n\"points\":[%s],\n\"values\":[%s],\n\"expected\":[%s]}"],
               name, frame, numel (col), merged_n, cells, pts, jnum (v), jnum (expected));
endfunction

qk = 0:860;
qcol = mod (qk, 41);
qrow = floor (qk / 41);

cases = {};
state = 20240611;
for n = [10, 30, 190]
  [idx, state] = pick_cells (n, state);
  col = mod (idx, 41); row = floor (idx / 41);
  v = field_value (col, row);
  for frame = {"m", "deg"}
    f = frame{1};
    [x, y] = coords (col, row, f);
    [xq, yq] = coords (qcol, qrow, f);
    e = griddata (x(:), y(:), v(:), xq(:), yq(:), "v4");
    cases{end+1} = jcase (sprintf ("%s_n%d", f, n), f, col, row, v, e, n);
  endfor
endfor

## Duplicates: 30 distinct cells, then 8 repeats of 5 of them (one cell three extra times)
## with shifted values, interleaved so duplicates are not adjacent.
[idx, state] = pick_cells (30, state);
rep = idx([3, 7, 7, 12, 20, 7, 25, 3]);
sh = [0.5, -0.25, 0.75, -0.5, 0.3, 0.1, -0.6, 0.2];
allidx = [idx(1:15), rep(1:4), idx(16:30), rep(5:8)];
col = mod (allidx, 41); row = floor (allidx / 41);
v = field_value (col, row);
v(16:19) += sh(1:4);
v(35:38) += sh(5:8);
for frame = {"m", "deg"}
  f = frame{1};
  [x, y] = coords (col, row, f);
  [ux, uy, uv] = merge_exact (x, y, v);
  [xq, yq] = coords (qcol, qrow, f);
  e = griddata (ux(:), uy(:), uv(:), xq(:), yq(:), "v4");
  cases{end+1} = jcase (sprintf ("%s_dup", f), f, col, row, v, e, numel (ux));
endfor

out = "crates/tidepool-core/tests/data/v4_golden.json";
fid = fopen (out, "w");
fprintf (fid, "{\"generator\":\"scripts/golden_v4.m, GNU Octave %s griddata v4\",\n", version ());
fprintf (fid, "\"query_order\":\"cell k = 0..860, col = k mod 41, row = k div 41\",\n");
fprintf (fid, "\"cases\":[\n%s\n]}\n", strjoin (cases, ",\n"));
fclose (fid);
printf ("wrote %s (%d cases)\n", out, numel (cases));
