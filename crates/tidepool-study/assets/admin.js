// Tidepool study: admin page. The server renders the page (login form, or the participants
// table); this script only does the POSTs that a plain link cannot: log in (the token goes in
// a JSON body, never in a URL), log out, and make a resume link for a participant.
// Text from the server is only ever put into the DOM with textContent.
(function () {
  "use strict";

  function $(id) { return document.getElementById(id); }

  // POST a JSON body (the server requires Content-Type application/json and a same-origin
  // Origin, which fetch sends). Resolves {status, data}; rejects on a network failure.
  function post(path, body) {
    return fetch(path, {
      method: "POST",
      headers: { "Content-Type": "application/json", "Accept": "application/json" },
      body: JSON.stringify(body),
      cache: "no-store",
      credentials: "same-origin" // the HttpOnly admin cookie
    }).then(function (res) {
      return res.text().then(function (text) {
        var data = null;
        try { data = text ? JSON.parse(text) : null; } catch (e) { data = null; }
        return { status: res.status, data: data };
      });
    });
  }

  function ok(r) { return r.status >= 200 && r.status < 300; }

  function errorText(r, fallback) {
    if (r && r.data && typeof r.data.error === "string" && r.data.error) return r.data.error;
    return fallback + (r ? " (HTTP " + r.status + ")" : "");
  }

  // ---------------------------------------------------------------- log in / out
  function login(ev) {
    ev.preventDefault();
    var err = $("login-error");
    var button = $("login");
    err.textContent = "";
    var token = $("token").value;
    if (!token) { err.textContent = "Please enter the admin token."; $("token").focus(); return; }
    button.disabled = true;
    post("/api/admin/login", { token: token }).then(function (r) {
      if (ok(r)) { window.location.replace("/admin"); return; }
      button.disabled = false;
      err.textContent = errorText(r, "Login failed.");
      $("token").select();
    }, function () {
      button.disabled = false;
      err.textContent = "The server could not be reached. Please try again.";
    });
  }

  function logout() {
    var button = $("logout");
    button.disabled = true;
    post("/api/admin/logout", {}).then(function (r) {
      if (ok(r)) { window.location.replace("/admin"); return; }
      button.disabled = false;
      note(button, "logout-error").textContent = errorText(r, "Logout failed.");
    }, function () {
      button.disabled = false;
      note(button, "logout-error").textContent = "The server could not be reached.";
    });
  }

  // The element right after `el` with class `cls`, made on first use.
  function note(el, cls) {
    var next = el.nextElementSibling;
    if (next && next.classList.contains(cls)) return next;
    var n = document.createElement("span");
    n.className = cls;
    el.parentNode.insertBefore(n, el.nextSibling);
    return n;
  }

  // ---------------------------------------------------------------- resume links
  // A new resume link replaces the participant's previous key, so it is made only on
  // request, and shown only here (it is a credential: whoever has it continues the session).
  function makeResumeLink(button) {
    var c = button.getAttribute("data-code");
    if (!c) return;
    var out = note(button, "resume-result");
    out.textContent = "";
    button.disabled = true;
    post("/api/admin/participants/" + encodeURIComponent(c) + "/resume", {}).then(function (r) {
      button.disabled = false;
      if (!(ok(r) && r.data && typeof r.data.link === "string" && r.data.link)) {
        out.classList.add("error");
        out.textContent = errorText(r, "No resume link could be made.");
        return;
      }
      out.classList.remove("error");
      var link = r.data.link;
      // The participant needs a full address; a link relative to this server is completed.
      try { link = new URL(link, window.location.href).href; } catch (e) { /* keep as sent */ }
      var l = document.createElement("code");
      l.className = "resume-url";
      l.textContent = link;
      out.appendChild(l);
      if (typeof r.data.resume_key === "string" && r.data.resume_key) {
        var k = document.createElement("span");
        k.className = "resume-key";
        k.appendChild(document.createTextNode("resume key: "));
        var kc = document.createElement("code");
        kc.textContent = r.data.resume_key;
        k.appendChild(kc);
        out.appendChild(k);
      }
      var n = document.createElement("span");
      n.className = "resume-note";
      n.textContent = "Give this link only to this participant; it replaces their previous resume key and ends their open sessions.";
      out.appendChild(n);
    }, function () {
      button.disabled = false;
      out.classList.add("error");
      out.textContent = "The server could not be reached. Please try again.";
    });
  }

  // ---------------------------------------------------------------- deletion
  // Deleting removes the participant's clicks, finishes, survey and sessions (logged on the
  // server); asked twice, because it cannot be undone.
  function deleteParticipant(button) {
    var c = button.getAttribute("data-code");
    if (!c) return;
    if (!window.confirm("Delete every click and answer of " + c + "? Their runs leave all exports and reports. This cannot be undone.")) return;
    var out = note(button, "delete-result");
    out.textContent = "";
    button.disabled = true;
    post("/api/admin/participants/" + encodeURIComponent(c) + "/delete", { confirm: true }).then(function (r) {
      if (ok(r)) {
        out.classList.remove("error");
        out.textContent = "deleted";
        return;
      }
      button.disabled = false;
      out.classList.add("error");
      out.textContent = errorText(r, "The participant could not be deleted.");
    }, function () {
      button.disabled = false;
      out.classList.add("error");
      out.textContent = "The server could not be reached. Please try again.";
    });
  }

  // ---------------------------------------------------------------- start-up
  function init() {
    if ($("login-form")) $("login-form").addEventListener("submit", login);
    if ($("logout")) $("logout").addEventListener("click", logout);
    // one listener for all rows (delegation), so rows need no ids
    document.addEventListener("click", function (ev) {
      var t = ev.target;
      var b = t && t.closest ? t.closest("button.resume-link") : null;
      if (b) { ev.preventDefault(); makeResumeLink(b); }
      var d = t && t.closest ? t.closest("button.delete") : null;
      if (d) { ev.preventDefault(); deleteParticipant(d); }
    });
    if ($("token")) $("token").focus();
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
