// airo_mission web console: state, live plots, state graph, event log, commands with the run's token.
// No libraries, no CDN: the field laptop may be offline.
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const WINDOW_S = 30, MAX_ROWS = 1200, MAX_LOG = 600;
  const params = new URLSearchParams(location.search);
  let token = params.get("token") || sessionStorage.getItem("airo-token") || "";
  if (params.get("token")) {  // keep the token out of the address bar (screenshots, shoulder surfers)
    sessionStorage.setItem("airo-token", token);
    history.replaceState(null, "", location.pathname);
  }
  const rows = [];
  let events = [], state = null, live = true, graphEl = null, drawPending = false, lastWall = null;
  window.airoLatenciesMs = [];  // tick -> page, measured when a row has been drawn (bench/bench_console.py)

  const fmt = (v, d, unit) => (v === null || v === undefined ? "–" : Number(v).toFixed(d) + (unit || ""));

  function renderState(s) {
    state = s;
    $("mission").textContent = s.mission;
    $("mode-label").textContent = s.live ? (s.result ? "live · ended" : "live") : "finished run (read-only)";
    $("step").textContent = s.step === null ? s.state : `${s.step} ${s.kind || ""}`;
    $("phase").textContent = s.phase || "–";
    $("attempt").textContent = s.attempt || "–";
    $("distance").textContent = fmt(s.distance_m, 3, " m");
    $("mode").textContent = s.mode || "–";
    $("speed").textContent = fmt(s.speed_mps, 3, " m/s");
    $("time").textContent = fmt(s.t_s, 2, " s");
    $("held").textContent = s.held ? "HELD" : "no";
    $("held").className = "v" + (s.held ? " on" : "");
    $("held").title = s.hold_reason || "";
    $("faults").textContent = s.faults.length ? s.faults.join(" · ") : "none";
    $("faults").className = "v" + (s.faults.length ? " on" : "");
    const result = $("result");
    result.textContent = s.result ? `${s.result}: ${s.reason}` : "";
    result.className = "result " + (s.result || "");
    document.body.dataset.state = s.state;
    document.body.dataset.result = s.result || "";
    for (const b of document.querySelectorAll("button[data-command]")) {
      const why = s.read_only ? s.availability[b.dataset.command] :
        !token ? "read-only: open the console with the URL printed at start (it carries the token)" :
        s.availability[b.dataset.command];
      b.disabled = !!why;
      b.title = why || `${b.textContent}: allowed now`;
    }
    highlight(s.state);
  }

  function highlight(name) {
    if (!graphEl) return;
    for (const li of graphEl.querySelectorAll("li")) {
      li.classList.toggle("current", li.dataset.state === name);
      li.classList.toggle("active-parent", li.dataset.state !== name && name.startsWith(li.dataset.state + "_"));
    }
  }

  function renderGraph(g) {
    graphEl = $("graph");
    graphEl.textContent = "";
    for (const st of g.states) {
      const li = document.createElement("li");
      li.dataset.state = st.name;
      const span = document.createElement("span");
      span.textContent = st.label;
      li.appendChild(span);
      if (st.children.length) {
        const ul = document.createElement("ul");
        for (const c of st.children) {
          const cl = document.createElement("li");
          cl.dataset.state = c;
          const cs = document.createElement("span");
          cs.textContent = c.slice(st.name.length + 1);
          cl.appendChild(cs);
          ul.appendChild(cl);
        }
        li.appendChild(ul);
      }
      graphEl.appendChild(li);
    }
    $("mermaid").textContent = g.mermaid;
    if (state) highlight(state.state);
  }

  function describe(e) {
    const skip = new Set(["event", "t_s", "distance_m"]);
    return Object.entries(e).filter(([k]) => !skip.has(k))
      .map(([k, v]) => `${k}=${typeof v === "object" ? JSON.stringify(v) : v}`).join(" ").slice(0, 200);
  }

  function logEvent(e, list) {
    const li = document.createElement("li");
    li.textContent = `${fmt(e.t_s, 2, " s").padStart(9)} ${fmt(e.distance_m, 3, " m").padStart(9)}  ${e.event}  ${describe(e)}`;
    if (/fault|interrupted|brake|timeout|lost/.test(e.event)) li.className = "fault";
    if (e.event.startsWith("operator") || e.event.startsWith("hold")) li.className = "operator";
    (list || $("events")).appendChild(li);
  }

  function renderLog(upTo) {
    const ol = $("events");
    ol.textContent = "";
    const frag = document.createDocumentFragment();
    for (const e of events.slice(Math.max(0, upTo - MAX_LOG), upTo)) logEvent(e, frag);
    ol.appendChild(frag);
    ol.parentElement.scrollTop = ol.parentElement.scrollHeight;
  }

  // ---------------------------------------------------------------- plots
  function plot(canvas, data, series, hlines) {
    const ctx = canvas.getContext("2d"), W = canvas.width, H = canvas.height, L = 44, R = 8, T = 8, B = 22;
    ctx.clearRect(0, 0, W, H);
    if (!data.length) return;
    const t1 = data[data.length - 1].t_s, t0 = Math.max(t1 - WINDOW_S, Math.min(data[0].t_s, t1 - 5)), span = t1 - t0;
    let lo = Infinity, hi = -Infinity;
    for (const r of data) for (const s of series) { const v = r[s.key]; if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }
    for (const h of hlines) { lo = Math.min(lo, h.value); hi = Math.max(hi, h.value); }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < 1e-6) { lo -= 0.5; hi += 0.5; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    const x = (t) => L + (t - t0) / span * (W - L - R), y = (v) => T + (hi - v) / (hi - lo) * (H - T - B);
    ctx.strokeStyle = "#e4e7ec"; ctx.fillStyle = "#5c6670"; ctx.font = "11px sans-serif"; ctx.lineWidth = 1;
    for (let i = 0; i <= 4; i++) {
      const v = lo + (hi - lo) * i / 4; ctx.beginPath(); ctx.moveTo(L, y(v)); ctx.lineTo(W - R, y(v)); ctx.stroke();
      ctx.fillText(v.toFixed(2), 2, y(v) + 4);
    }
    ctx.fillText(`${t0.toFixed(0)} s`, L, H - 6); ctx.fillText(`${t1.toFixed(1)} s`, W - R - 40, H - 6);
    for (const h of hlines) {
      ctx.strokeStyle = h.color; ctx.setLineDash([5, 4]); ctx.beginPath();
      ctx.moveTo(L, y(h.value)); ctx.lineTo(W - R, y(h.value)); ctx.stroke(); ctx.setLineDash([]);
    }
    let lx = L + 6;
    for (const s of series) {
      ctx.strokeStyle = s.color; ctx.lineWidth = 1.6; ctx.beginPath(); let pen = false;
      for (const r of data) {
        if (r.t_s < t0) continue;
        const v = r[s.key];
        if (v === null) { pen = false; continue; }
        if (pen) ctx.lineTo(x(r.t_s), y(v)); else { ctx.moveTo(x(r.t_s), y(v)); pen = true; }
      }
      ctx.stroke(); ctx.fillStyle = s.color; ctx.fillText(s.label, lx, T + 10); lx += ctx.measureText(s.label).width + 14;
    }
    for (const h of hlines) { ctx.fillStyle = h.color; ctx.fillText(h.label, lx, T + 10); lx += ctx.measureText(h.label).width + 14; }
  }

  function draw() {
    drawPending = false;
    const data = rows;
    const th = state && state.threshold ? [{ value: state.threshold.value, color: "#b42318", label: `threshold ${state.threshold.value}` }] : [];
    plot($("plot-detector"), data, [{ key: "detector_statistic", color: "#0b63c5", label: state && state.detector ? state.detector : "statistic" }], th);
    plot($("plot-theta"), data, [{ key: "theta3_deg", color: "#0b63c5", label: "θ3" }, { key: "theta3d_deg", color: "#e8590c", label: "θ3d" }], []);
    if (lastWall !== null) {
      const ms = Date.now() - lastWall * 1000;
      window.airoLatenciesMs.push(ms);
      if (window.airoLatenciesMs.length > 100000) window.airoLatenciesMs.shift();
      document.body.dataset.latencyMs = ms.toFixed(1);
      lastWall = null;
    }
  }
  const schedule = () => { if (!drawPending) { drawPending = true; requestAnimationFrame(draw); } };

  // ---------------------------------------------------------------- commands
  async function send(button) {
    const command = button.dataset.command;
    const args = command === "jog" ? { distance_m: Number(button.dataset.distance) } :
      command === "note" ? { text: $("note-text").value } : {};
    const msg = $("command-message");
    msg.textContent = `${button.textContent}: sent…`;
    try {
      const r = await fetch("/api/commands", {
        method: "POST", headers: { "Content-Type": "application/json", "Authorization": "Bearer " + token },
        body: JSON.stringify({ command, args }),
      });
      const body = await r.json();
      if (command === "note" && r.status === 202) $("note-text").value = "";
      msg.textContent = r.status === 202 ? `${button.textContent}: accepted` :
        `${button.textContent}: ${r.status === 409 ? "refused: " + body.reason : body.error}`;
    } catch (err) {
      msg.textContent = `${button.textContent}: no answer (${err})`;
    }
    document.body.dataset.lastCommand = msg.textContent;
  }

  // ---------------------------------------------------------------- live and replay
  function onMessage(ev) {
    const m = JSON.parse(ev.data);
    if (m.type === "end") { source.close(); $("mode-label").textContent = "live · ended (stream closed)"; return; }
    if (m.type === "row") {
      rows.push(m.row); if (rows.length > MAX_ROWS) rows.splice(0, rows.length - MAX_ROWS);
      lastWall = m.wall_s; schedule();
    }
    if (m.type === "event") {
      events.push(m.event); logEvent(m.event);
      const ol = $("events"); while (ol.childElementCount > MAX_LOG) ol.removeChild(ol.firstChild);
      ol.parentElement.scrollTop = ol.parentElement.scrollHeight;
    }
    if (m.state) renderState(m.state);
  }

  let source = null;
  async function start() {
    for (const b of document.querySelectorAll("button[data-command]")) b.addEventListener("click", () => send(b));
    const [g, h] = await Promise.all([fetch("/api/graph").then((r) => r.json()), fetch("/api/history").then((r) => r.json())]);
    renderGraph(g);
    live = h.live;
    events = h.events;
    if (live) {
      rows.push(...h.rows);
      renderLog(events.length);
      source = new EventSource("/api/events");
      source.onmessage = onMessage;
      source.onerror = () => { if (!(state && state.result)) $("mode-label").textContent = "live · reconnecting"; };
    } else {
      const all = h.rows, [t0, t1] = h.t_range_s, scrub = $("scrub");
      $("timeline").hidden = false;
      scrub.min = t0; scrub.max = t1; scrub.value = t1;
      let pending = null;
      const show = async () => {
        const t = Number(scrub.value);
        $("scrub-label").textContent = `${t.toFixed(2)} s`;
        const s = await fetch(`/api/state?t=${t}`).then((r) => r.json());
        rows.length = 0; rows.push(...all.filter((r) => r.t_s <= t));
        renderState(s); renderLog(s.events_until); schedule();
      };
      scrub.addEventListener("input", () => { clearTimeout(pending); pending = setTimeout(show, 60); });
      await show();
    }
    const s = await fetch("/api/state").then((r) => r.json());
    if (live) renderState(s);
    schedule();
  }
  start();
})();
