// Tidepool study: participant page. Plain script, no framework, no network access other
// than the study server's /api. The server is the authority on everything (path rule,
// budget, which scenario comes next); this page only draws what the server sent.
// Text from the server or the participant is only ever put into the DOM with textContent.
(function () {
  "use strict";

  var STORAGE_KEY = "tidepool.participant"; // localStorage: the code only, a convenience (not a credential)
  var KEY_STORAGE = "tidepool.resume";      // sessionStorage: {code, key, noted} for the current participant
  var VALUE_MAX = 20; // fixed colour scale 0..20 (chlorophyll, ug/L), the same in every scenario

  // Viridis at 11 evenly spaced stops (matplotlib), interpolated linearly in between.
  var VIRIDIS = [
    [68, 1, 84], [72, 36, 117], [65, 68, 135], [53, 95, 141], [42, 120, 142],
    [33, 145, 140], [34, 168, 132], [68, 191, 112], [122, 209, 81], [189, 223, 38],
    [253, 231, 37]
  ];

  var LAND = "#d6c8a8"; // land (no data): known to the participant, never sampled

  // The colour of a value: on the study's fixed 0..VALUE_MAX, or on the range the server
  // sends for a field of other values (an imported depth).
  function colour(value) {
    var lo = 0, hi = VALUE_MAX;
    if (sc && sc.range) { lo = sc.range[0]; hi = sc.range[1]; }
    return colourAt(hi > lo ? (Number(value) - lo) / (hi - lo) : 0.5);
  }

  // The colour at fraction t (0 low, 1 high) of the scale.
  function colourAt(t) {
    if (!isFinite(t)) t = 0;
    t = Math.min(1, Math.max(0, t));
    var x = t * (VIRIDIS.length - 1);
    var i = Math.min(VIRIDIS.length - 2, Math.floor(x));
    var f = x - i;
    var a = VIRIDIS[i], b = VIRIDIS[i + 1];
    return "rgb(" + Math.round(a[0] + f * (b[0] - a[0])) + "," +
      Math.round(a[1] + f * (b[1] - a[1])) + "," +
      Math.round(a[2] + f * (b[2] - a[2])) + ")";
  }

  function $(id) { return document.getElementById(id); }

  // ---------------------------------------------------------------- state
  var code = null;          // participant code, as the server stores it (also in localStorage)
  var state = null;         // last State from the server
  var sc = null;            // local view of the current scenario (see loadScenario)
  var clickChain = Promise.resolve(); // clicks are sent one after another, in order
  var queued = [];          // cells clicked but not yet answered by the server
  var finishing = false;
  var hover = null;         // {col,row} under the mouse, or null
  var cellPx = 20;          // CSS pixels per square
  var resumeHint = false;
  var recruitment = null;   // {via, study_id?, session_id?} from a recruitment link, sent on join
  var lockedCode = null;    // code from a recruitment link (the code field is then read-only)
  var completionTimer = null;

  function storeCode(c) {
    try { if (c) localStorage.setItem(STORAGE_KEY, c); else localStorage.removeItem(STORAGE_KEY); } catch (e) { /* private mode */ }
  }
  function storedCode() {
    try { return localStorage.getItem(STORAGE_KEY); } catch (e) { return null; }
  }

  // The resume key lives in sessionStorage only: it survives a reload (so the panel and the
  // done page can show it again) but not the closing of the tab, and never leaves this tab.
  function storedKey(forCode) {
    try {
      var k = JSON.parse(sessionStorage.getItem(KEY_STORAGE) || "null");
      if (k && typeof k.key === "string" && k.key && (!forCode || k.code === forCode)) return k;
    } catch (e) { /* private mode or garbage */ }
    return null;
  }
  function storeKey(k) {
    try { if (k) sessionStorage.setItem(KEY_STORAGE, JSON.stringify(k)); else sessionStorage.removeItem(KEY_STORAGE); } catch (e) { /* private mode */ }
  }
  // A key from the server. The same key again (already noted) does not bring the panel back.
  function rememberKey(forCode, key) {
    var old = storedKey(forCode);
    storeKey({ code: forCode, key: key, noted: !!(old && old.key === key && old.noted) });
  }

  // The server's form of a code (trim, NFC, lower case), to compare codes from different sources.
  function normCode(c) {
    c = String(c || "").trim();
    if (c.normalize) c = c.normalize("NFC");
    return c.toLowerCase();
  }

  // ---------------------------------------------------------------- HTTP
  function sleep(ms) { return new Promise(function (r) { setTimeout(r, ms); }); }

  // One request. Resolves {status, data}; rejects only on a network failure or timeout.
  function request(method, path, body) {
    var ctrl = typeof AbortController === "function" ? new AbortController() : null;
    var timer = ctrl ? setTimeout(function () { ctrl.abort(); }, 15000) : null;
    // same-origin credentials (the default, said explicitly): the HttpOnly session cookie
    var opts = { method: method, headers: { "Accept": "application/json" }, cache: "no-store", credentials: "same-origin" };
    if (ctrl) opts.signal = ctrl.signal;
    if (body !== undefined) {
      opts.headers["Content-Type"] = "application/json";
      opts.body = JSON.stringify(body);
    }
    return fetch(path, opts).then(function (res) {
      return res.text().then(function (text) {
        var data = null;
        try { data = text ? JSON.parse(text) : null; } catch (e) { data = null; }
        return { status: res.status, data: data, retryAfter: res.headers.get("Retry-After") };
      });
    }).finally(function () { if (timer) clearTimeout(timer); });
  }

  // The same request again and again (same body, so the same seq) until the server gives
  // an answer that is not a network failure or a 5xx. The server applies a retried click
  // once, so this is safe. Resolves {status, data} with status < 500.
  function requestWithRetry(method, path, body, onTrouble) {
    var delay = 500;
    function attempt() {
      return request(method, path, body).then(function (r) {
        if (r.status >= 500) throw new Error("server error " + r.status);
        return r;
      }).catch(function () {
        if (onTrouble) onTrouble(true);
        return sleep(delay).then(function () {
          delay = Math.min(delay * 2, 5000);
          return attempt();
        });
      });
    }
    return attempt().then(function (r) {
      if (onTrouble) onTrouble(false);
      return r;
    });
  }

  function errorText(r, fallback) {
    if (r && r.data && typeof r.data.error === "string" && r.data.error) return r.data.error;
    if (r && r.status === 429) {
      var secs = parseInt(r.retryAfter, 10);
      return "Too many attempts. Please wait" + (secs > 0 ? " " + secs + " seconds" : " a moment") + " and try again.";
    }
    return fallback + (r ? " (HTTP " + r.status + ")" : "");
  }

  // The server does not know this browser for this code (no or another session cookie).
  function needsKey(r) {
    return !!(r && r.status === 403 && r.data && r.data.need === "resume_key");
  }

  function participantPath(suffix) {
    return "/api/participants/" + encodeURIComponent(code) + (suffix || "");
  }

  function connectionTrouble(on) {
    var el = $("status");
    if (on) {
      el.textContent = "Connection problem, retrying\u2026 (nothing you did is lost)";
      el.classList.add("visible");
    } else {
      el.textContent = "";
      el.classList.remove("visible");
    }
  }

  // ---------------------------------------------------------------- stages
  var PAGES = { welcome: "welcome-page", scenario: "scenario-page", survey: "survey-page", done: "done-page", withdrawn: "withdrawn-page" };

  function showStage(stage) {
    document.body.setAttribute("data-stage", stage);
    Object.keys(PAGES).forEach(function (k) { $(PAGES[k]).hidden = (k !== stage); });
    updateKeyPanel();
    window.scrollTo(0, 0);
  }

  // The new resume key stays on screen (scenario or survey) until it has been noted; the done
  // page shows it in its own line.
  function updateKeyPanel() {
    var stage = document.body.getAttribute("data-stage");
    var k = code ? storedKey(code) : null;
    var show = !!(k && !k.noted && (stage === "scenario" || stage === "survey"));
    $("resume-key-shown").textContent = show ? k.key : "";
    $("resume-key-panel").hidden = !show;
  }

  function keyNoted() {
    var k = code ? storedKey(code) : null;
    if (k) { k.noted = true; storeKey(k); }
    updateKeyPanel();
    if (sc) layout(); // the grid may grow into the space the panel took
  }

  function showDone(s) {
    var link = $("completion-link");
    var url = null;
    if (typeof s.completion_url === "string" && s.completion_url) {
      try {
        var u = new URL(s.completion_url, window.location.href);
        // only web links: never javascript:, data: and the like, whatever the server sent
        if (u.protocol === "https:" || u.protocol === "http:") url = u.href;
      } catch (e) { url = null; }
    }
    if (url) {
      link.setAttribute("href", url);
      $("completion-line").hidden = false;
      if (completionTimer === null) {
        completionTimer = setTimeout(function () { completionTimer = null; window.location.assign(url); }, 3000);
      }
    } else {
      link.removeAttribute("href");
      $("completion-line").hidden = true;
    }
    var k = code ? storedKey(code) : null;
    $("resume-key-done").textContent = k ? k.key : "";
    $("resume-key-done-line").hidden = !k;
  }

  function applyState(s) {
    if (!s || typeof s !== "object") return;
    state = s;
    if (typeof s.code === "string" && s.code) code = s.code;
    if (code && typeof s.resume_key === "string" && s.resume_key) rememberKey(code, s.resume_key);
    if (s.stage === "scenario" && s.scenario) {
      loadScenario(s);
      showStage("scenario");
      layout();
    } else if (s.stage === "survey") {
      sc = null;
      showStage("survey");
    } else if (s.stage === "done") {
      sc = null;
      showDone(s);
      showStage("done");
    } else if (s.stage === "withdrawn") {
      // Nothing of a withdrawn participant stays in the browser: no key, no code to resume.
      sc = null;
      storeKey(null);
      storeCode(null);
      showStage("withdrawn");
    } else {
      showStage("welcome");
    }
  }

  function resync() {
    if (!code) return Promise.resolve();
    return requestWithRetry("GET", participantPath(), undefined, connectionTrouble).then(function (r) {
      if (r.status === 200 && r.data) applyState(r.data);
      else if (needsKey(r)) lostSession(r);
    });
  }

  // The session cookie is gone or belongs to someone else: back to the welcome page with the
  // code filled in and the resume-key box open (pre-filled if this tab still knows the key).
  function lostSession(r) {
    dropQueued();
    sc = null; state = null;
    showStage("welcome");
    $("code").value = lockedCode || code || "";
    var k = code ? storedKey(code) : null;
    askForKey(errorText(r, "Please enter your resume key to continue."), k ? k.key : "");
  }

  function askForKey(msg, key) {
    $("resume-key-row").hidden = false;
    if (key) $("resume-key").value = key;
    $("welcome-error").textContent = msg;
    $("resume-key").focus(); // and scroll to it: the form is at the bottom of a long page
  }

  // ---------------------------------------------------------------- welcome
  function startSession(ev) {
    ev.preventDefault();
    var err = $("welcome-error");
    err.textContent = "";
    var c = $("code").value.trim();
    if (!c) { err.textContent = "Please enter your participant code."; $("code").focus({ preventScroll: true }); return; }
    var k = $("resume-key-row").hidden ? "" : $("resume-key").value.trim();
    var box = $("consent");
    if (box && !box.checked) {
      err.textContent = "Please read the consent text and tick the box to agree before you start.";
      box.focus({ preventScroll: true });
      return;
    }
    join(c, $("name").value.trim(), k);
  }

  // POST /api/participants. On success the server sets the session cookie and, for a new
  // participant or a resume with a key, sends the resume key to show.
  function join(c, n, resumeKey) {
    var err = $("welcome-error");
    var body = { code: c };
    if (n) body.name = n;
    if (resumeKey) body.resume_key = resumeKey;
    if (recruitment) body.recruitment = recruitment;
    if ($("consent") && $("consent").checked) body.consent = true;
    $("start").disabled = true;
    return requestWithRetry("POST", "/api/participants", body, connectionTrouble).then(function (r) {
      $("start").disabled = false;
      if (r.status === 200 && r.data) {
        code = (typeof r.data.code === "string" && r.data.code) ? r.data.code : c;
        storeCode(code);
        var old = storedKey();
        if (old && old.code !== code) storeKey(null); // another participant's key
        $("resume-key").value = "";
        $("resume-key-row").hidden = true;
        resumeHint = true;
        applyState(r.data);
      } else {
        // (no showStage when already there: it would scroll the error out of view)
        if (document.body.getAttribute("data-stage") !== "welcome") showStage("welcome");
        if (!$("code").value) $("code").value = c;
        if (needsKey(r)) askForKey(errorText(r, "Please enter your resume key."), "");
        else err.textContent = errorText(r, "This code was not accepted.");
      }
    });
  }

  // ---------------------------------------------------------------- scenario
  function key(col, row) { return col + "," + row; }

  function loadScenario(s) {
    var scn = s.scenario;
    var sameScenario = sc && sc.id === scn.id;
    sc = {
      id: scn.id,
      cols: scn.cols | 0 || 41,
      rows: scn.rows | 0 || 21,
      spacing: Number(scn.spacing_m) || 10,
      budget: Number(scn.budget) || 0,
      start: scn.start,
      values: new Map(),
      waypoints: (scn.waypoints || []).map(function (w) { return { col: w.col, row: w.row }; }),
      samples: 0,
      budgetLeft: Number(scn.budget_left) || 0,
      nextSeq: Number(scn.next_seq) || 1,
      done: false,
      assisted: !!scn.assisted,
      suggestion: null,
      land: new Set((scn.land || []).map(function (c) { return key(c.col, c.row); })),
      track: scn.track && scn.track.length ? scn.track.map(function (c) { return { col: c.col, row: c.row }; }) : null,
      range: Array.isArray(scn.value_range) && scn.value_range.length === 2 &&
        isFinite(scn.value_range[0]) && isFinite(scn.value_range[1]) ? scn.value_range : null
    };
    setSuggestion(scn.suggestion);
    $("assist-hint").hidden = !sc.assisted;
    (scn.samples || []).forEach(function (p) { sc.values.set(key(p.col, p.row), p.value); });
    sc.samples = sc.values.size;
    if (!sameScenario) { queued = []; hover = null; queueChanged(); }

    var title = s.practice ? "Practice scenario (not counted)" :
      "Scenario " + s.position + " of " + s.count;
    $("scenario-title").textContent = title;
    document.title = title + " \u2013 Tidepool study";
    $("grid").setAttribute("data-cols", String(sc.cols));
    $("grid").setAttribute("data-rows", String(sc.rows));
    $("grid").setAttribute("data-land", String(sc.land.size));
    $("scale-label").textContent = (10 * sc.spacing) + " m";
    if (!sameScenario) setMessage(resumeHint && sc.nextSeq > 1 ? "Welcome back: you continue where you left off." : "");
    resumeHint = false;
    updateCounters();
  }

  function isExhausted() { return !sc || sc.done || sc.budgetLeft <= 0; }

  function setMessage(text, kind) {
    var m = $("message");
    m.textContent = text || "";
    m.className = "message" + (kind ? " " + kind : "");
  }

  function updateCounters() {
    if (!sc) return;
    $("recorded").textContent = String(sc.samples);
    $("remaining").textContent = String(sc.budgetLeft);
    var low = sc.budgetLeft < 50;
    $("remaining").classList.toggle("low", low);
    $("remaining-line").classList.toggle("low", low);
    $("grid").setAttribute("data-revealed", String(sc.samples));
    $("grid").setAttribute("data-next-seq", String(sc.nextSeq));
    $("grid").classList.toggle("exhausted", isExhausted());
    if (isExhausted()) {
      setMessage("No samples left. Press \u201cFinish this scenario\u201d to go on.", "empty");
    }
  }

  // Size the canvas: as wide as its box allows, low enough to fit the window; squares square.
  function layout() {
    if (!sc || $("scenario-page").hidden) return;
    var wrap = $("grid-wrap");
    var canvas = $("grid");
    var main = wrap.parentNode;
    var side = main.querySelector(".side");
    var cs = window.getComputedStyle(main);
    var availW = main.clientWidth;
    if (cs.flexDirection !== "column") {
      availW -= side.offsetWidth + (parseFloat(cs.columnGap) || 0);
    }
    var top = wrap.getBoundingClientRect().top + window.scrollY;
    var belowH = 70; // scale bar and message line
    var availH = window.innerHeight - top - belowH;
    var byW = Math.floor(availW / sc.cols);
    var byH = Math.floor(availH / sc.rows);
    // fit the width; also fit the height unless the window is very low (then scroll).
    // Squares of at least 6 px where the width allows; a wide area (201 columns) goes
    // down to 2 px rather than push squares out of sight.
    var least = Math.min(6, Math.max(2, byW));
    cellPx = Math.max(least, Math.min(byW, Math.max(byH, 12)));
    var cssW = cellPx * sc.cols, cssH = cellPx * sc.rows;
    var dpr = window.devicePixelRatio || 1;
    wrap.style.width = cssW + "px";
    canvas.style.width = cssW + "px";
    canvas.style.height = cssH + "px";
    canvas.width = Math.round(cssW * dpr);
    canvas.height = Math.round(cssH * dpr);
    $("scale-bar").style.width = (10 * cellPx) + "px";
    draw();
    drawColourbar();
  }

  function cellX(col) { return col * cellPx; }
  function cellY(row) { return (sc.rows - 1 - row) * cellPx; } // row 0 at the bottom

  function draw() {
    if (!sc) return;
    var canvas = $("grid");
    var ctx = canvas.getContext("2d");
    var dpr = canvas.width / (cellPx * sc.cols);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    var W = cellPx * sc.cols, H = cellPx * sc.rows;
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, W, H);

    // land, as a chart shows it
    ctx.fillStyle = LAND;
    sc.land.forEach(function (k) {
      var p = k.split(",");
      ctx.fillRect(cellX(+p[0]), cellY(+p[1]), cellPx, cellPx);
    });

    // revealed squares
    sc.values.forEach(function (v, k) {
      var p = k.split(",");
      ctx.fillStyle = colour(v);
      ctx.fillRect(cellX(+p[0]), cellY(+p[1]), cellPx, cellPx);
    });

    // faint grid lines so that the squares can be aimed at
    ctx.strokeStyle = "rgba(255,255,255,0.09)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (var c = 1; c < sc.cols; c++) { ctx.moveTo(c * cellPx + 0.5, 0); ctx.lineTo(c * cellPx + 0.5, H); }
    for (var r = 1; r < sc.rows; r++) { ctx.moveTo(0, r * cellPx + 0.5); ctx.lineTo(W, r * cellPx + 0.5); }
    ctx.stroke();

    // path: start, then the waypoints
    var half = cellPx / 2;
    if (sc.start && sc.waypoints.length) {
      ctx.lineJoin = "round";
      ctx.lineCap = "round";
      [["rgba(0,0,0,0.8)", Math.max(3, cellPx * 0.22)], ["#fff", Math.max(1.5, cellPx * 0.09)]].forEach(function (st) {
        ctx.strokeStyle = st[0];
        ctx.lineWidth = st[1];
        ctx.beginPath();
        // Round land the way is the track the server sent; else straight to each waypoint.
        var way = sc.track || [sc.start].concat(sc.waypoints);
        ctx.moveTo(cellX(way[0].col) + half, cellY(way[0].row) + half);
        way.slice(1).forEach(function (w) { ctx.lineTo(cellX(w.col) + half, cellY(w.row) + half); });
        ctx.stroke();
      });
      sc.waypoints.forEach(function (w) {
        ctx.fillStyle = "#fff";
        ctx.beginPath();
        ctx.arc(cellX(w.col) + half, cellY(w.row) + half, Math.max(2, cellPx * 0.14), 0, 2 * Math.PI);
        ctx.fill();
      });
      // where the robot is now
      var last = sc.waypoints[sc.waypoints.length - 1];
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(cellX(last.col) + half, cellY(last.row) + half, Math.max(4, cellPx * 0.36), 0, 2 * Math.PI);
      ctx.stroke();
    }

    // start cell: a white frame with an inner dark frame, visible on any colour
    if (sc.start) {
      var sx = cellX(sc.start.col), sy = cellY(sc.start.row);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#fff";
      ctx.strokeRect(sx + 1, sy + 1, cellPx - 2, cellPx - 2);
      ctx.strokeStyle = "#e4572e";
      ctx.strokeRect(sx + 3.5, sy + 3.5, cellPx - 7, cellPx - 7);
    }

    // the planner's suggestion: a cyan diamond with a dark outline, visible on any colour
    if (sc.suggestion && !queued.length) {
      var gx = cellX(sc.suggestion.col) + half, gy = cellY(sc.suggestion.row) + half;
      var rad = Math.max(5, cellPx * 0.45);
      [["rgba(0,0,0,0.85)", 4], ["#35d0ff", 2]].forEach(function (st) {
        ctx.strokeStyle = st[0];
        ctx.lineWidth = st[1];
        ctx.beginPath();
        ctx.moveTo(gx, gy - rad); ctx.lineTo(gx + rad, gy); ctx.lineTo(gx, gy + rad); ctx.lineTo(gx - rad, gy);
        ctx.closePath();
        ctx.stroke();
      });
    }

    // clicks on their way to the server
    queued.forEach(function (q) {
      ctx.strokeStyle = "#ffd84d";
      ctx.setLineDash([3, 3]);
      ctx.lineWidth = 2;
      ctx.strokeRect(cellX(q.col) + 2, cellY(q.row) + 2, cellPx - 4, cellPx - 4);
      ctx.setLineDash([]);
    });

    // square under the mouse
    if (hover && !isExhausted()) {
      ctx.strokeStyle = "#ffd84d";
      ctx.lineWidth = 3;
      ctx.strokeRect(cellX(hover.col) + 1.5, cellY(hover.row) + 1.5, cellPx - 3, cellPx - 3);
    }
  }

  function drawColourbar() {
    var cb = $("colorbar");
    var cssH = Math.max(120, Math.min(260, cellPx * sc.rows - 80));
    var cssW = 24;
    var dpr = window.devicePixelRatio || 1;
    cb.style.width = cssW + "px";
    cb.style.height = cssH + "px";
    cb.width = Math.round(cssW * dpr);
    cb.height = Math.round(cssH * dpr);
    var ctx = cb.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    for (var y = 0; y < cssH; y++) {
      ctx.fillStyle = colourAt(1 - y / (cssH - 1)); // high at the top
      ctx.fillRect(0, y, cssW, 1);
    }
    ctx.strokeStyle = "#666";
    ctx.lineWidth = 1;
    ctx.strokeRect(0.5, 0.5, cssW - 1, cssH - 1);
  }

  function cellAt(ev) {
    var rect = $("grid").getBoundingClientRect();
    if (!sc || rect.width <= 0 || rect.height <= 0) return null;
    var x = (ev.clientX - rect.left) / rect.width * sc.cols;
    var y = (ev.clientY - rect.top) / rect.height * sc.rows;
    var col = Math.floor(x), rowFromTop = Math.floor(y);
    if (col < 0 || col >= sc.cols || rowFromTop < 0 || rowFromTop >= sc.rows) return null;
    return { col: col, row: sc.rows - 1 - rowFromTop };
  }

  var down = null; // cell where the current press began

  function onPointerMove(ev) {
    if (ev.pointerType === "touch") return; // no hover on touch screens
    var c = cellAt(ev);
    if ((c && hover && c.col === hover.col && c.row === hover.row) || (!c && !hover)) return;
    hover = c;
    draw();
  }
  function onPointerLeave() { if (hover) { hover = null; draw(); } }
  function onPointerDown(ev) {
    if (ev.button !== undefined && ev.button > 0) return; // left button / touch / pen only
    down = cellAt(ev);
  }
  function onPointerUp(ev) {
    var c = cellAt(ev);
    var d = down;
    down = null;
    if (!c || !d || c.col !== d.col || c.row !== d.row) return; // a drag, not a click
    if (ev.pointerType !== "touch") { hover = c; }
    clickCell(c);
  }
  function onPointerCancel() { down = null; }

  function clickCell(c) {
    if (!sc || finishing) return;
    if (isExhausted()) {
      setMessage("No samples left. Press \u201cFinish this scenario\u201d to go on.", "empty");
      return;
    }
    // Where the robot will be when this click is sent: the server refuses a waypoint on the
    // robot's own cell ("already here"), so such a click (e.g. the second half of a
    // double-click) is not a new waypoint and is not sent.
    var at = queued.length ? queued[queued.length - 1] : robotCell();
    if (at && at.col === c.col && at.row === c.row) return;
    if (sc.land.has(key(c.col, c.row))) {
      setMessage("That square is land: choose a square in the water.", "error");
      return;
    }
    // Every other click is kept, however slow the server: it is sent when its turn comes.
    var scenarioId = sc.id;
    var item = { col: c.col, row: c.row };
    queued.push(item);
    setSuggestion(null); // the suggestion was for the state before this click
    queueChanged();
    draw();
    clickChain = clickChain.then(function () { return sendClick(scenarioId, item); })
      .catch(function (e) { dropQueued(); if (window.console) console.error(e); });
  }

  // The robot's cell: the last waypoint the server accepted, or the start.
  function robotCell() {
    if (!sc) return null;
    if (sc.waypoints.length) return sc.waypoints[sc.waypoints.length - 1];
    return sc.start || null;
  }

  // Show how many clicks are on their way, and expose the number for the browser tests.
  function queueChanged() {
    var n = queued.length;
    $("grid").setAttribute("data-queued", String(n));
    var w = $("waiting");
    w.textContent = n ? "Waiting for the server\u2026 (" + n + ")" : "";
    w.hidden = n === 0;
  }

  // Send one click. The seq is fixed when the request is first built (the next one the
  // server expects) and the identical request is repeated on network failure, so the
  // server applies it at most once.
  function sendClick(scenarioId, item) {
    if (!sc || sc.id !== scenarioId || queued.indexOf(item) < 0) return Promise.resolve();
    if (isExhausted()) { dropQueued(); draw(); return Promise.resolve(); }
    var body = { scenario: scenarioId, seq: sc.nextSeq, col: item.col, row: item.row };
    return requestWithRetry("POST", participantPath("/clicks"), body, connectionTrouble).then(function (r) {
      if (!sc || sc.id !== scenarioId) return;
      var i;
      if (r.status === 200 && r.data) {
        i = queued.indexOf(item);
        if (i >= 0) queued.splice(i, 1);
        queueChanged();
        applyClick(r.data, body.seq);
      } else if (r.status === 409 && /already here/i.test(errorText(r, ""))) {
        // A click on the robot's own cell that slipped through: nothing happened, nothing to say.
        i = queued.indexOf(item);
        if (i >= 0) queued.splice(i, 1);
        queueChanged();
        draw();
      } else if (needsKey(r)) {
        lostSession(r);
      } else {
        // Refused: say why, drop what is still queued, and make sure we agree with the server.
        dropQueued();
        setMessage(errorText(r, "This waypoint was not accepted."), "error");
        draw();
        var msg = $("message").textContent;
        return resync().then(function () {
          if (sc && !isExhausted()) setMessage(msg, "error");
        });
      }
    });
  }

  function dropQueued() { queued = []; queueChanged(); }

  // The planner's suggested next waypoint (assisted conditions): a cell the server sent,
  // drawn as a marker and named on the canvas for tests and screen readers.
  function setSuggestion(cell) {
    var ok = cell && typeof cell.col === "number" && typeof cell.row === "number" &&
      cell.col >= 0 && cell.row >= 0 && cell.col < sc.cols && cell.row < sc.rows;
    sc.suggestion = ok ? { col: cell.col, row: cell.row } : null;
    var g = $("grid");
    if (sc.suggestion) g.setAttribute("data-suggestion", sc.suggestion.col + "," + sc.suggestion.row);
    else g.removeAttribute("data-suggestion");
  }

  function applyClick(d, seq) {
    var answeredSeq = Number(d.seq) || seq;
    if (answeredSeq < sc.nextSeq) return; // already applied
    if (!queued.length) setSuggestion(d.suggestion);
    (d.revealed || []).forEach(function (p) { sc.values.set(key(p.col, p.row), p.value); });
    sc.samples = typeof d.samples === "number" ? d.samples : sc.values.size;
    if (typeof d.budget_left === "number") sc.budgetLeft = d.budget_left;
    if (d.position) sc.waypoints.push({ col: d.position.col, row: d.position.row });
    if (sc.track && Array.isArray(d.leg)) {
      d.leg.slice(1).forEach(function (c) { sc.track.push({ col: c.col, row: c.row }); });
    }
    sc.nextSeq = answeredSeq + 1;
    if (d.done) sc.done = true;
    if (!isExhausted()) setMessage("");
    updateCounters();
    draw();
  }

  function confirmFinish() {
    if (sc.budgetLeft <= 0 || sc.done) return true;
    return window.confirm("You still have " + sc.budgetLeft +
      " samples left. Finish this scenario anyway?");
  }

  function finishScenario() {
    if (!sc || finishing) return;
    var scenarioId = sc.id;
    // Nothing on its way: ask at once (inside the click). Otherwise let the pending clicks
    // arrive first, so that the count in the question is the final one.
    var asked = queued.length === 0;
    if (asked && !confirmFinish()) return;
    finishing = true;
    $("finish").disabled = true;
    clickChain.then(function () {
      if (!sc || sc.id !== scenarioId) return null;
      if (!asked && !confirmFinish()) return null;
      setMessage("Saving\u2026");
      return requestWithRetry("POST", participantPath("/finish"), { scenario: scenarioId }, connectionTrouble).then(function (r) {
        if (r.status === 200 && r.data) {
          setMessage("");
          applyState(r.data);
          return null;
        }
        if (needsKey(r)) { lostSession(r); return null; }
        // e.g. the scenario was already finished by an earlier attempt: follow the server
        var msg = errorText(r, "Could not finish this scenario.");
        return resync().then(function () {
          if (sc && sc.id === scenarioId) setMessage(msg, "error");
        });
      });
    }).finally(function () {
      finishing = false;
      $("finish").disabled = false;
    });
  }

  // ---------------------------------------------------------------- survey
  function submitSurvey(ev) {
    ev.preventDefault();
    var err = $("survey-error");
    err.textContent = "";
    var body = { answers: surveyAnswers() };
    $("survey-submit").disabled = true;
    requestWithRetry("POST", participantPath("/survey"), body, connectionTrouble).then(function (r) {
      $("survey-submit").disabled = false;
      if (r.status === 200 && r.data) { applyState(r.data); return null; }
      if (needsKey(r)) { lostSession(r); return null; }
      var msg = errorText(r, "Your answers could not be saved.");
      return resync().then(function () {
        if (state && state.stage === "survey") err.textContent = msg;
      });
    });
  }

  // Every question of the form (made by the server from the study file) by its data-qid and
  // data-kind; unanswered questions are left out (the server checks the required ones).
  function surveyAnswers() {
    var answers = {};
    Array.prototype.forEach.call(document.querySelectorAll("#survey-form .question"), function (q) {
      var id = q.getAttribute("data-qid");
      var kind = q.getAttribute("data-kind");
      var ticked = function () {
        var out = [];
        Array.prototype.forEach.call(q.querySelectorAll("input[type=checkbox], input[type=radio]"), function (b) {
          if (b.checked) out.push(b.value);
        });
        return out;
      };
      var field = q.querySelector("textarea, input[type=text], input[type=number]");
      if (kind === "free_text" || kind === "short_text") {
        if (field.value.trim()) answers[id] = field.value;
      } else if (kind === "number") {
        if (field.value.trim() !== "") answers[id] = Number(field.value);
      } else if (kind === "strategies") {
        var chosen = ticked();
        var other = q.querySelector("input.other");
        answers[id] = { chosen: chosen, other: (chosen.indexOf("other") >= 0 && other) ? other.value : "" };
      } else if (kind === "single_choice") {
        var one = ticked();
        if (one.length) answers[id] = one[0];
      } else if (kind === "multiple_choice") {
        answers[id] = ticked();
      } else if (kind === "likert") {
        var point = ticked();
        if (point.length) answers[id] = Number(point[0]);
      }
    });
    return answers;
  }

  // ---------------------------------------------------------------- withdrawal
  function withdraw() {
    if (!window.confirm("Withdraw from the study? Your clicks and answers will be deleted. This cannot be undone.")) return;
    $("withdraw").disabled = true;
    requestWithRetry("POST", participantPath("/withdraw"), { confirm: true }, connectionTrouble).then(function (r) {
      $("withdraw").disabled = false;
      if (r.status === 200 && r.data) { applyState(r.data); return; }
      if (needsKey(r)) { lostSession(r); return; }
      $("withdraw-error").textContent = errorText(r, "Withdrawing did not work; please try again or ask the experimenter.");
    });
  }

  // ---------------------------------------------------------------- start-up
  function init() {
    $("welcome-form").addEventListener("submit", startSession);
    $("survey-form").addEventListener("submit", submitSurvey);
    $("finish").addEventListener("click", finishScenario);
    if ($("strategy-other")) {
      $("strategy-other").addEventListener("change", function () {
        $("survey-other").disabled = !this.checked;
        if (this.checked) $("survey-other").focus();
      });
    }
    $("withdraw").addEventListener("click", withdraw);
    $("new-participant").addEventListener("click", function () {
      // The next person must not inherit this participant's code, key or recruitment link.
      if (completionTimer !== null) { clearTimeout(completionTimer); completionTimer = null; }
      storeCode(null);
      storeKey(null);
      code = null; state = null; sc = null;
      recruitment = null; lockedCode = null;
      replaceUrl(window.location.pathname);
      $("welcome-form").reset();
      $("survey-form").reset();
      $("code").readOnly = false;
      $("resume-key-row").hidden = true;
      $("welcome-error").textContent = "";
      if ($("survey-other")) $("survey-other").disabled = true;
      showStage("welcome");
      $("code").focus({ preventScroll: true });
    });
    $("resume-key-ok").addEventListener("click", keyNoted);

    var g = $("grid");
    g.addEventListener("pointermove", onPointerMove);
    g.addEventListener("pointerleave", onPointerLeave);
    g.addEventListener("pointerdown", onPointerDown);
    g.addEventListener("pointerup", onPointerUp);
    g.addEventListener("pointercancel", onPointerCancel);
    g.addEventListener("contextmenu", function (e) { e.preventDefault(); });

    var relayout = function () { if (sc) layout(); };
    window.addEventListener("resize", relayout);
    if (typeof ResizeObserver === "function") new ResizeObserver(relayout).observe(document.querySelector(".scenario-main"));
    if (window.matchMedia) {
      // a move to a screen with another pixel ratio
      try { window.matchMedia("(resolution: " + (window.devicePixelRatio || 1) + "dppx)").addEventListener("change", relayout); } catch (e) { /* old browser */ }
    }

    loadLimits();
    readRecruitment();

    // A resume link from the admin (#code=..&resume=..): fills in the code and the key, and
    // the person presses Start. It never joins by itself: a link someone else made would
    // otherwise silently move this browser into their session. The fragment is removed
    // first, so the key stays out of the history.
    var resume = readResumeLink();
    if (resume) {
      if (lockedCode && normCode(lockedCode) !== normCode(resume.code)) {
        // the resume link names the participant; a recruitment query for another code is stale
        recruitment = null; lockedCode = null;
        $("code").readOnly = false;
      }
      $("code").value = resume.code;
      showStage("welcome");
      askForKey("To continue as \u201c" + resume.code + "\u201d, check that this is your code and press Start.", resume.key);
      $("start").focus({ preventScroll: true });
      return;
    }

    var saved = storedCode();
    // A recruitment link for another code wins over what an earlier participant left here.
    if (saved && lockedCode && normCode(saved) !== normCode(lockedCode)) saved = null;
    if (!saved) { welcome(); return; }
    code = saved;
    resumeHint = true;
    requestWithRetry("GET", participantPath(), undefined, connectionTrouble).then(function (r) {
      if (r.status === 200 && r.data) {
        applyState(r.data);
      } else if (r.status === 403) {
        // known code, but this browser has no session for it (any more): ask for the key
        showStage("welcome");
        $("code").value = lockedCode || saved;
        var k = storedKey(saved);
        askForKey(errorText(r, "Please enter your resume key to continue."), k ? k.key : "");
      } else {
        // unknown code (e.g. a fresh database): start over on the welcome page
        storeCode(null);
        code = null;
        showStage("welcome");
        $("code").value = lockedCode || saved;
      }
    });
  }

  function welcome() {
    showStage("welcome");
    $("code").focus({ preventScroll: true });
  }

  function replaceUrl(url) {
    try { window.history.replaceState(null, "", url); } catch (e) { /* old browser: keep it */ }
  }

  // Input limits come from the server (one limit, kept there); the HTML has the same defaults
  // in case this request fails.
  function loadLimits() {
    request("GET", "/api/study").then(function (r) {
      var l = r.status === 200 && r.data && r.data.limits;
      if (!l) return;
      setMaxLength("code", l.code_chars);
      setMaxLength("name", l.name_chars);
      ["survey-strategy", "survey-changed", "survey-other"].forEach(function (id) { setMaxLength(id, l.text_chars); });
    }).catch(function () { /* keep the defaults */ });
  }
  function setMaxLength(id, n) {
    n = Number(n);
    if ($(id) && isFinite(n) && n > 0 && Math.floor(n) === n) $(id).maxLength = n;
  }

  // Recruitment links: /?code=ABC, or Prolific's /?PROLIFIC_PID=..&STUDY_ID=..&SESSION_ID=..
  // The code is filled in and locked; the join says where the participant came from.
  function readRecruitment() {
    var q;
    try { q = new URLSearchParams(window.location.search); } catch (e) { return; }
    var pid = (q.get("PROLIFIC_PID") || "").trim();
    var c = (q.get("code") || "").trim();
    if (pid) {
      recruitment = { via: "prolific" };
      var study = (q.get("STUDY_ID") || "").trim(), session = (q.get("SESSION_ID") || "").trim();
      if (study) recruitment.study_id = study;
      if (session) recruitment.session_id = session;
      lockedCode = pid;
    } else if (c) {
      recruitment = { via: "link" };
      lockedCode = c;
    } else {
      return;
    }
    $("code").value = lockedCode;
    $("code").readOnly = true;
  }

  // #code=..&resume=.. ; removed from the address bar (path and query stay) as soon as read.
  function readResumeLink() {
    var h = window.location.hash;
    if (!h || h.length < 2) return null;
    var p;
    try { p = new URLSearchParams(h.slice(1)); } catch (e) { return null; }
    var c = (p.get("code") || "").trim(), k = (p.get("resume") || "").trim();
    if (!c && !k) return null;
    replaceUrl(window.location.pathname + window.location.search);
    if (!c || !k) { if (c && !lockedCode) $("code").value = c; return null; }
    return { code: c, key: k };
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
