// airo_mission web console: state, pipe map, live plots, state graph, event log, commands with the run's token.
// Plots by uPlot (vendored in /static, MIT; docs/operating.md): no CDN, the field laptop may be offline.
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
  // this tab's id for the control lock (one commander at a time): random, kept for the tab only
  let clientId = sessionStorage.getItem("airo-client");
  if (!clientId) {
    const bytes = new Uint8Array(6); crypto.getRandomValues(bytes);
    clientId = Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
    sessionStorage.setItem("airo-client", clientId);
  }
  const me = "console " + clientId;
  const rows = [];
  let events = [], state = null, live = true, graphEl = null, drawPending = false, lastWall = null;
  let connected = false;  // buttons stay disabled until the page is live (the stream is open)
  window.airoLatenciesMs = [];  // tick -> page, measured when a row has been drawn (bench/bench_console.py)

  const fmt = (v, d, unit) => (v === null || v === undefined ? "–" : Number(v).toFixed(d) + (unit || ""));

  function renderState(s) {
    state = s;
    $("mission").textContent = s.mission;
    $("mode-label").textContent = s.live ? (s.result ? "live · ended" : connected ? "live" : "connecting") : "finished run (read-only)";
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
    renderMap(s);
    renderButtons(s);
    highlight(s.state);
  }

  function whyNot(s, command) {
    if (s.read_only) return s.availability[command];
    if (!token) return "read-only: open the console with the URL printed at start (it carries the token)";
    if (!connected) return "not live yet: connecting to the run";
    const holder = s.control ? s.control.holder : "";
    if (holder && holder !== me && command !== "brake") return `control is held by ${holder}: take control first`;
    return s.availability[command];
  }

  function renderButtons(s) {
    for (const b of document.querySelectorAll("button[data-command]")) {
      const why = whyNot(s, b.dataset.command);
      b.disabled = !!why;
      b.title = why || `${b.textContent}: allowed now`;
    }
    const holder = s.control ? s.control.holder : "";
    const el = $("control-holder");
    el.textContent = !holder ? "nobody" : holder === me ? "you" : holder;
    el.className = !holder ? "" : holder === me ? "you" : "other";
    const canControl = connected && !!token && !s.read_only && !s.result;
    $("take-control").disabled = !canControl || holder === me;
    $("release-control").disabled = !canControl || holder !== me;
  }

  function renderMap(s) {
    const m = s.map || {};
    $("backend").textContent = s.backend || m.backend || "–";
    $("backend").className = "backend " + (s.backend || "");
    document.title = `${s.backend ? s.backend + " · " : ""}${s.mission} · airo_mission console`;
    $("chainage").textContent = m.chainage_m === null || m.chainage_m === undefined ? "–" :
      fmt(m.chainage_m, 3, " m") + (m.datum ? ` (datum ${m.datum})` : "");
    $("next-feature").textContent = m.next_feature ? m.next_feature.text : "no bend or tee ahead";
    $("step-end").textContent = m.step_end ? m.step_end.text : "–";
    const stop = m.inspect;
    $("inspect").hidden = !stop;
    if (stop) {
      $("inspect-label").textContent = stop.label;
      $("inspect-code").textContent = stop.code ? `[${stop.code}]` : "";
      $("inspect-note").textContent = stop.note || "";
      $("inspect-countdown").textContent = `${stop.remaining_s.toFixed(1)} s of ${stop.dwell_s} s` + (stop.held ? " (held)" : "");
    }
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

  // ---------------------------------------------------------------- plots (uPlot)
  // colours of the state bands drawn behind the series: what the run was doing at each moment
  const BAND = [[/held|hold/, "rgba(181, 71, 8, 0.16)"], [/traverse/, "rgba(6, 118, 71, 0.14)"],
    [/backoff|retry/, "rgba(180, 35, 24, 0.12)"], [/approach/, "rgba(11, 99, 197, 0.08)"],
    [/inspect/, "rgba(95, 60, 160, 0.12)"]];
  const bandColor = (name) => { for (const [re, c] of BAND) if (re.test(name)) return c; return null; };
  const plots = {};

  function bandsHook(u) {  // shaded x ranges of the states, under the series
    const xs = u.data[0], st = u.bandStates || [];
    if (!xs.length) return;
    const { ctx } = u, top = u.bbox.top, h = u.bbox.height;
    let start = 0;
    for (let i = 1; i <= xs.length; i++) {
      if (i < xs.length && st[i] === st[start]) continue;
      const c = bandColor(st[start] || "");
      if (c) {
        const x0 = u.valToPos(xs[start], "x", true), x1 = u.valToPos(xs[i - 1], "x", true);
        ctx.fillStyle = c; ctx.fillRect(x0, top, Math.max(1, x1 - x0), h);
      }
      start = i;
    }
  }

  function thresholdHook(u) {  // the detector's threshold, dashed across the plot
    if (u.threshold === null || u.threshold === undefined) return;
    const { ctx } = u, y = u.valToPos(u.threshold, "y", true);
    ctx.save(); ctx.strokeStyle = "#b42318"; ctx.setLineDash([6, 4]); ctx.lineWidth = 1.5 * devicePixelRatio;
    ctx.beginPath(); ctx.moveTo(u.bbox.left, y); ctx.lineTo(u.bbox.left + u.bbox.width, y); ctx.stroke(); ctx.restore();
  }

  function makePlot(el, unit, series) {
    const width = Math.max(300, el.clientWidth || 560);
    const opts = {
      width, height: 220, legend: { live: false },
      scales: { x: { time: false }, y: { range: (u, lo, hi) => {
        if (u.threshold !== null && u.threshold !== undefined) { lo = Math.min(lo, 0); hi = Math.max(hi, u.threshold * 1.15); }
        if (!isFinite(lo) || !isFinite(hi)) return [-1, 1];
        if (hi - lo < 1e-6) return [lo - 0.5, hi + 0.5];
        return uPlot.rangeNum(lo, hi, 0.1, true);  // rounded ends, as the ticks
      } } },
      axes: [{ label: "run time [s]", size: 40 }, { label: unit, size: 56 }],
      series: [{ label: "t", value: (u, v) => (v === null ? "–" : v.toFixed(2) + " s") }, ...series],
      hooks: { drawClear: [bandsHook], draw: [thresholdHook] },
    };
    const u = new uPlot(opts, [[], ...series.map(() => [])], el);
    u.threshold = null; u.bandStates = [];
    return u;
  }

  function holds() {  // [start, end] of every hold, from the events (a hold is not in the rows' state)
    const out = [];
    for (const e of events) {
      if (e.event === "hold_started") out.push([e.t_s, Infinity]);
      else if (e.event === "hold_ended" && out.length) out[out.length - 1][1] = e.t_s;
    }
    return out;
  }

  function windowed(keys) {
    if (!rows.length) return { cols: [[], ...keys.map(() => [])], states: [] };
    const t1 = rows[rows.length - 1].t_s, t0 = t1 - WINDOW_S, held = holds();
    const sel = rows.filter((r) => r.t_s >= t0);
    const isHeld = (t) => held.some(([a, b]) => t >= a && t <= b);
    return { cols: [sel.map((r) => r.t_s), ...keys.map((k) => sel.map((r) => (r[k] === undefined ? null : r[k])))],
      states: sel.map((r) => (isHeld(r.t_s) ? "held" : r.state || "")) };
  }

  function draw() {
    drawPending = false;
    if (typeof uPlot === "undefined") return;
    if (!plots.detector) {
      const unit = state && state.threshold && state.threshold.name === "threshold_sigma" ? "statistic [σ]" : "statistic [deg]";
      plots.detector = makePlot($("plot-detector"), unit, [{ label: "statistic", stroke: "#0b63c5", width: 1.6,
        value: (u, v) => (v === null ? "–" : v.toFixed(2)) }]);
      plots.theta = makePlot($("plot-theta"), "θ3 [deg]", [
        { label: "θ3", stroke: "#0b63c5", width: 1.6, value: (u, v) => (v === null ? "–" : v.toFixed(1) + "°") },
        { label: "θ3d", stroke: "#e8590c", width: 1.4, dash: [5, 4], value: (u, v) => (v === null ? "–" : v.toFixed(1) + "°") }]);
    }
    const det = windowed(["detector_statistic"]), th = windowed(["theta3_deg", "theta3d_deg"]);
    plots.detector.threshold = state && state.threshold ? state.threshold.value : null;
    plots.detector.bandStates = det.states; plots.theta.bandStates = th.states;
    plots.detector.setData(det.cols); plots.theta.setData(th.cols);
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
        method: "POST", headers: { "Content-Type": "application/json", "Authorization": "Bearer " + token,
          "X-Airo-Client": clientId },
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

  async function control(action) {
    const msg = $("command-message");
    try {
      const r = await fetch("/api/control", {
        method: "POST", headers: { "Content-Type": "application/json", "Authorization": "Bearer " + token,
          "X-Airo-Client": clientId },
        body: JSON.stringify({ action }),
      });
      const body = await r.json();
      msg.textContent = r.status === 200 ? `control: ${body.holder === me ? "you have it" : body.holder || "nobody"}` :
        `control: ${body.reason || body.error}`;
      if (r.status === 200 && state) { state.control = { holder: body.holder }; renderButtons(state); }
    } catch (err) {
      msg.textContent = `control: no answer (${err})`;
    }
  }

  function setConnected(on) {
    connected = on;
    if (state) renderButtons(state);
  }

  // ---------------------------------------------------------------- live and replay
  function onMessage(ev) {
    const m = JSON.parse(ev.data);
    if (m.type === "end") { source.close(); setConnected(false); $("mode-label").textContent = "live · ended (stream closed)"; return; }
    if (!connected && !(m.state && m.state.result)) connected = true;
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
    $("take-control").addEventListener("click", () => control("take"));
    $("release-control").addEventListener("click", () => control("release"));
    const [g, h] = await Promise.all([fetch("/api/graph").then((r) => r.json()), fetch("/api/history").then((r) => r.json())]);
    renderGraph(g);
    live = h.live;
    events = h.events;
    if (live) {
      rows.push(...h.rows);
      renderLog(events.length);
      source = new EventSource("/api/events");
      source.onmessage = onMessage;
      source.onerror = () => {
        setConnected(false);
        if (!(state && state.result)) $("mode-label").textContent = "live · reconnecting";
      };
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
