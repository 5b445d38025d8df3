// Kansei Face control page: pause, limits, a test line, and what the engine did with each
// line, over the viewer's WebSocket (/ws). Protocol: docs/streaming/control.md.
"use strict";

(function () {
  const query = new URLSearchParams(window.location.search);
  // Remote use: the page is opened as /control?token=TOKEN and hands the token on to /ws.
  const TOKEN = query.get("token");
  const WS_BASE = `${window.location.protocol === "https:" ? "wss" : "ws"}://${window.location.host}/ws`;
  const WS_URL = TOKEN ? `${WS_BASE}?token=${encodeURIComponent(TOKEN)}` : WS_BASE;
  const BACKOFF_MIN_MS = 250;
  const BACKOFF_MAX_MS = 8000;
  const DRAW_EVERY_MS = 200; // the "now" bars: five times a second is plenty for people
  const MAX_LOCAL_LINES = 30;
  const MAX_CORRECTIONS_SHOWN = 50;
  const SHORT_TEXT = 40; // characters of a line named in a button's label
  const DEFAULT_EMOTIONS = ["happiness", "surprise", "fear", "anger", "disgust", "sadness"];
  // Plain words for why a line did not move the face (the analysis message's "reason").
  const REASONS = {
    rate: "too fast: over the per-viewer rate",
    bot: "from a bot",
    command: "a chat command",
    calm: "too calm to show",
    paused: "the face was paused",
    capped: "held down by a limit",
    off: "its emotion is switched off",
    unknown: "no words it knows",
    trigger: "handled by a trigger",
    denied: "the allow/deny lists",
    removed: "removed by a moderator",
    busy: "the engine was too busy",
  };
  const STATES = {
    connected: "connected",
    connecting: "connecting",
    authorising: "authorising",
    retrying: "retrying",
    sending: "sending",
    stopped: "stopped",
  };
  // Timing controls: [key, label, min, max, step, unit].
  const TIMING = [
    ["hold", "hold", 0.2, 30, 0.1, "s"], // streamer.engine.controls.HOLD_RANGE
    ["fade", "fade", 0.1, 10, 0.1, "s"], // FADE_RANGE
    ["mood_weight", "chat mood", 0, 1, 0.05, ""],
  ];

  const state = {
    emotions: DEFAULT_EMOTIONS.slice(),
    controls: { paused: false, caps: {}, off: [], hold: 1, fade: 1.2, mood_weight: 1 }, // until the hello
    now: {},
    status: null,
    lines: [], // from analysis messages, for a server whose status has no "recent" part
    socket: null,
    connected: false,
    connects: 0,
    backoff: BACKOFF_MIN_MS,
    statuses: 0,
    controlsSeen: 0,
    badMessages: 0,
    lastDraw: 0,
    sent: [],
    live: true,
    corrections: [], // the server's list (a "corrections" message), oldest first
    correctionsSeen: 0,
    heldRecent: null, // lines waiting to be shown while a correction control has focus
  };

  const $ = (id) => document.getElementById(id);
  const el = (tag, props, ...children) => {
    const node = document.createElement(tag);
    if (props) for (const [k, v] of Object.entries(props)) {
      if (k === "class") node.className = v; else if (k === "text") node.textContent = v;
      else node.setAttribute(k, v);
    }
    for (const c of children) node.append(c);
    return node;
  };
  const isObject = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
  const num = (v, fallback) => (typeof v === "number" && Number.isFinite(v) ? v : fallback);
  const text = (v) => (typeof v === "string" ? v : v === null || v === undefined ? "" : String(v));
  const fmt = (v, step) => (step >= 1 ? String(Math.round(v)) : (Math.round(v * 100) / 100).toString());

  // ---- building the limits ------------------------------------------------------------------
  function buildLimits() {
    const caps = $("caps");
    caps.replaceChildren();
    for (const name of state.emotions) {
      const id = `cap-${name}`;
      const on = el("input", { type: "checkbox", id: `on-${name}`, "aria-label": `${name} on` });
      on.checked = true;
      on.addEventListener("change", sendOff);
      const range = el("input", { type: "range", id, min: "0", max: "1", step: "0.05", value: "1" });
      const out = el("output", { id: `${id}-out`, for: id, text: "1" });
      range.addEventListener("input", () => { out.textContent = fmt(Number(range.value), 0.05); });
      range.addEventListener("change", () => sendControl({ caps: { [name]: Number(range.value) } }));
      const label = el("label", { for: id }, name, el("span", { class: "sr-only", text: " at most" }));
      caps.append(el("div", { class: "cap" }, on, label, range, out));
    }
    const timing = $("timing");
    timing.replaceChildren();
    for (const [key, label, min, max, step, unit] of TIMING) {
      const id = `ctl-${key}`;
      const range = el("input", { type: "range", id, min: String(min), max: String(max), step: String(step) });
      const out = el("output", { id: `${id}-out`, for: id });
      range.addEventListener("input", () => { out.textContent = fmt(Number(range.value), step) + (unit ? ` ${unit}` : ""); });
      range.addEventListener("change", () => sendControl({ [key]: Number(range.value) }));
      timing.append(el("div", { class: "cap" }, el("span"), el("label", { for: id, text: label }), range, out));
    }
    const bars = $("now");
    bars.replaceChildren();
    for (const name of state.emotions) {
      bars.append(el("div", { class: "bar", "data-name": name },
        el("span", { class: "name", text: name }),
        el("span", { class: "track" }, el("span", { class: "fill" })),
        el("span", { class: "value", text: "0" })));
    }
    showControls(state.controls);
  }

  function sendOff() {
    const off = state.emotions.filter((name) => !$(`on-${name}`).checked);
    sendControl({ off });
  }

  // ---- showing what the engine says -----------------------------------------------------
  function showControls(c) {
    const paused = c.paused === true;
    const pause = $("pause");
    pause.setAttribute("aria-pressed", String(paused));
    pause.textContent = paused ? "Resume" : "Pause";
    pause.classList.toggle("paused", paused);
    $("pause-state").textContent = paused
      ? "Paused: the face is at rest; chat lines are counted, not shown."
      : "The face follows chat.";
    document.body.classList.toggle("is-paused", paused);
    const caps = isObject(c.caps) ? c.caps : {};
    const off = Array.isArray(c.off) ? c.off : [];
    for (const name of state.emotions) {
      const range = $(`cap-${name}`);
      if (!range) continue;
      const value = Math.min(1, Math.max(0, num(caps[name], 1)));
      if (document.activeElement !== range) range.value = String(value);
      $(`cap-${name}-out`).textContent = fmt(Number(range.value), 0.05);
      $(`on-${name}`).checked = !off.includes(name);
    }
    for (const [key, , min, max, step, unit] of TIMING) {
      const range = $(`ctl-${key}`);
      if (!range) continue;
      const value = Math.min(max, Math.max(min, num(c[key], Number(range.value) || min)));
      if (document.activeElement !== range) range.value = String(value);
      $(`ctl-${key}-out`).textContent = fmt(Number(range.value), step) + (unit ? ` ${unit}` : "");
    }
  }

  function onHello(msg) {
    if (Array.isArray(msg.emotions)) {
      const names = msg.emotions.filter((n) => typeof n === "string");
      if (names.length) state.emotions = names;
    }
    if (isObject(msg.controls)) Object.assign(state.controls, msg.controls);
    buildLimits();
    // A replay plays a recording: nothing sent to it changes the face, so say so.
    const replay = msg.live === false;
    for (const input of document.querySelectorAll("#pause, #line, #send, #limits input")) {
      input.disabled = replay;
    }
    if (replay) say("This is a replay of a recording: nothing here changes it.");
    state.live = !replay;
    if (!replay) ask({ type: "corrections" });
  }

  function onControls(msg) {
    state.controlsSeen++;
    Object.assign(state.controls, msg);
    showControls(state.controls);
    const who = text(msg.user) ? ` by ${text(msg.user)}` : "";
    if (msg.source && msg.source !== "ws") say(`Changed from ${text(msg.source)}${who}.`);
  }

  function linkItem(link) {
    if (!isObject(link)) return null;
    const st = STATES[link.state] || "unknown";
    return el("li", { class: `link ${st}` },
      el("span", { class: "name", text: text(link.name) }),
      el("span", { class: `badge ${st}`, text: st }),
      el("span", { class: "detail", text: text(link.detail) }));
  }

  function showLinks(id, links, none) {
    const list = $(id);
    const items = (Array.isArray(links) ? links : []).map(linkItem).filter(Boolean);
    list.replaceChildren(...(items.length ? items : [el("li", { class: "note", text: none })]));
  }

  function showTriggers(triggers) {
    const rows = (Array.isArray(triggers) ? triggers : []).filter(isObject).map((t) => {
      const ready = num(t.ready_in, 0);
      return el("tr", null,
        el("th", { scope: "row", text: text(t.name) }),
        el("td", { text: `${fmt(num(t.cooldown, 0), 0.1)} s` }),
        el("td", { text: ready > 0 ? `in ${Math.ceil(ready)} s` : "ready" }),
        el("td", { text: String(num(t.fired, 0)) }),
        el("td", { text: String(num(t.held, 0)) }));
    });
    $("triggers").querySelector("tbody").replaceChildren(...rows);
    $("triggers").hidden = rows.length === 0;
    $("no-triggers").hidden = rows.length > 0;
  }

  function showReasons(reasons) {
    const counts = isObject(reasons) ? reasons : {};
    const items = [];
    const keys = Object.keys(REASONS).concat(Object.keys(counts).filter((k) => !(k in REASONS)));
    for (const key of keys) {
      const words = REASONS[key] || key;
      const n = num(counts[key], 0);
      items.push(el("div", { class: n > 0 ? "reason counted" : "reason", "data-reason": key },
        el("dt", { text: words }), el("dd", { text: String(n) })));
    }
    $("reasons").replaceChildren(...items);
  }

  function what(line) {
    const fired = text(line.trigger);
    if (fired && (line.moved === true || line.reason === "trigger")) {
      return { kind: "moved", words: `fired trigger ${fired}` };
    }
    if (line.moved === false || (line.reason && line.moved !== true)) {
      const why = REASONS[line.reason] || text(line.reason) || "did not move the face";
      return { kind: "held", words: why };
    }
    const top = text(line.top);
    const trig = text(line.trigger);
    const words = trig ? `fired trigger ${trig}` : top ? `moved the face: ${top}` : "moved the face";
    return { kind: "moved", words };
  }

  const short = (words) => (words.length > SHORT_TEXT ? `${words.slice(0, SHORT_TEXT - 1)}…` : words);

  // "Wrong? it was…": a line the engine read (id > 0) can be corrected to what it showed.
  function fixControls(line) {
    const id = num(line.id, 0);
    if (!(id > 0) || !state.live) return null;
    const said = short(text(line.text));
    const pick = el("select", { class: "fix-emotion", "data-id": String(id),
      "aria-label": `what “${said}” really showed` });
    pick.append(el("option", { value: "", text: "wrong? it was…" }));
    for (const name of state.emotions.concat(["calm"])) pick.append(el("option", { value: name, text: name }));
    const button = el("button", { type: "button", class: "fix-send", "data-id": String(id),
      "aria-label": `Correct “${said}”`, text: "Correct" });
    button.addEventListener("click", () => {
      if (!pick.value) { say("Pick what the line really showed first."); pick.focus(); return; }
      if (send({ type: "correct", id, emotion: pick.value })) say(`Corrected: “${said}” was ${pick.value}.`);
    });
    return el("div", { class: "fix" }, pick, button);
  }

  function showRecent(lines) {
    // A status a second would rebuild the list under a correction being chosen: wait.
    const focused = document.activeElement;
    if (focused && focused.closest && focused.closest("#recent .fix")) { state.heldRecent = lines; return; }
    state.heldRecent = null;
    const items = lines.filter(isObject).slice(-MAX_LOCAL_LINES).reverse().map((line) => {
      const w = what(line);
      const who = [text(line.source), text(line.user)].filter(Boolean).join(" · ");
      const item = el("li", { class: `line ${w.kind}` },
        el("span", { class: "said", text: text(line.text) }),
        el("span", { class: "who", text: who }),
        el("span", { class: "did", text: w.words }));
      const fix = fixControls(line);
      if (fix) item.append(fix);
      return item;
    });
    $("recent").replaceChildren(...items);
    $("no-lines").hidden = items.length > 0;
  }

  function showCorrections(list) {
    state.corrections = (Array.isArray(list) ? list : []).filter(isObject);
    const items = state.corrections.slice(-MAX_CORRECTIONS_SHOWN).reverse().map((c) => {
      const said = text(c.text);
      const label = text(c.label) === "neutral" ? "calm" : text(c.label);
      const undo = el("button", { type: "button", class: "undo",
        "aria-label": `Undo “${short(said)}” was ${label}`, text: "Undo" });
      undo.disabled = !state.live;
      undo.addEventListener("click", () => {
        send({ type: "undo_correction", channel: text(c.channel), number: num(c.number, 0) });
      });
      const shown = text(c.shown) ? ` (shown: ${text(c.shown) === "neutral" ? "calm" : text(c.shown)})` : "";
      return el("li", { class: "correction" },
        el("span", { class: "said", text: said }),
        undo,
        el("span", { class: "was", text: `was ${label}${shown} · ${text(c.channel)}` }));
    });
    $("corrections").replaceChildren(...items);
    $("no-corrections").hidden = items.length > 0;
  }

  function onCorrection(msg) {
    state.correctionsSeen++;
    const c = isObject(msg.correction) ? msg.correction : {};
    const label = text(c.label) === "neutral" ? "calm" : text(c.label);
    const who = text(msg.user) && msg.source !== "ws" ? ` by ${text(msg.user)}` : "";
    say(msg.action === "undone"
      ? `Took back: “${short(text(c.text))}” was ${label}.`
      : `Corrected${who}: “${short(text(c.text))}” was ${label}; similar lines read so now.`);
    if (state.live) ask({ type: "corrections" }); // the list as the server keeps it
  }

  function onStatus(msg) {
    state.statuses++;
    state.status = msg;
    showLinks("outputs", msg.outputs, "none");
    showLinks("sources", msg.sources, "none (--chat twitch:CHANNEL adds one)");
    showTriggers(msg.triggers);
    showReasons(msg.reasons);
    const recent = Array.isArray(msg.recent) ? msg.recent : [];
    showRecent(recent.length ? recent : state.lines);
  }

  // Between two status messages (and on a server without "recent"), analyses show at once.
  function onAnalysis(msg) {
    const mix = isObject(msg.mix) ? msg.mix : msg.emotions; // the line's emotion mix
    const top = isObject(mix) ? Object.entries(mix)
      .filter(([, v]) => typeof v === "number").sort((a, b) => b[1] - a[1])[0] : null;
    state.lines.push({ id: msg.id, t: msg.t, source: msg.source, user: msg.user, text: msg.text,
      moved: msg.moved, reason: msg.reason, trigger: msg.trigger, top: top && top[1] > 0 ? top[0] : null });
    if (state.lines.length > MAX_LOCAL_LINES) state.lines.splice(0, state.lines.length - MAX_LOCAL_LINES);
    const recent = state.status && Array.isArray(state.status.recent) ? state.status.recent : [];
    if (!recent.length) showRecent(state.lines);
  }

  function onFrame(msg) {
    if (!isObject(msg.emotions)) { state.badMessages++; return; }
    state.now = msg.emotions;
    const t = performance.now();
    if (t - state.lastDraw < DRAW_EVERY_MS) return;
    state.lastDraw = t;
    for (const bar of $("now").children) {
      const v = Math.min(1, Math.max(0, num(state.now[bar.dataset.name], 0)));
      bar.querySelector(".fill").style.width = `${Math.round(v * 100)}%`;
      bar.querySelector(".value").textContent = v.toFixed(2);
    }
  }

  function say(words) { $("message").textContent = words; }

  const HANDLERS = {
    hello: onHello, frame: onFrame, status: onStatus, controls: onControls, analysis: onAnalysis,
    correction: onCorrection, corrections: (msg) => showCorrections(msg.corrections),
    error: (msg) => say(`The engine refused that: ${text(msg.message)}`),
  };

  function handleMessage(raw) {
    let msg;
    try { msg = JSON.parse(raw); } catch (e) { state.badMessages++; return; }
    if (!isObject(msg) || typeof msg.type !== "string") { state.badMessages++; return; }
    const handler = HANDLERS[msg.type];
    if (!handler) return;
    try { handler(msg); } catch (e) { state.badMessages++; }
  }

  // ---- sending --------------------------------------------------------------------------
  function send(obj) {
    const socket = state.socket;
    if (!socket || socket.readyState !== WebSocket.OPEN) {
      say("Not connected: the change was not sent (reconnecting…).");
      return false;
    }
    socket.send(JSON.stringify(obj));
    state.sent.push(obj);
    if (state.sent.length > 20) state.sent.shift();
    return true;
  }

  // What the page asks for itself (not the user's changes: those are in state.sent).
  function ask(obj) {
    const socket = state.socket;
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(obj));
  }

  function sendControl(fields) { return send(Object.assign({ type: "control" }, fields)); }

  $("pause").addEventListener("click", () => {
    sendControl({ paused: !(state.controls.paused === true) });
  });

  $("say").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const input = $("line");
    const line = input.value.trim();
    if (!line) return;
    if (send({ type: "text", text: line })) {
      input.value = ""; // cleared once sent, ready for the next one
      say(`Sent: ${line}`);
    }
  });

  // ---- a VRM model kept for the viewer (upload.js) --------------------------------------
  async function keepModel(file) {
    const out = $("avatar-message");
    out.classList.remove("error");
    out.textContent = `sending ${file.name}…`;
    const kept = await window.kanseiUpload.upload(file);
    state.avatar = kept.error ? { error: kept.error } : { name: kept.name };
    if (kept.error) {
      out.textContent = kept.error;
      out.classList.add("error");
      return;
    }
    out.textContent = "";
    const link = document.createElement("a");
    link.href = `/?avatar=${encodeURIComponent(kept.name)}`;
    link.textContent = `/?avatar=${kept.name}`;
    out.append(`${kept.name} is kept in your config folder (avatars/${kept.name}.vrm); the viewer shows it at `, link);
  }

  window.addEventListener("dragover", (ev) => { ev.preventDefault(); });
  window.addEventListener("drop", (ev) => {
    ev.preventDefault();
    const file = ev.dataTransfer && ev.dataTransfer.files[0];
    if (file) keepModel(file);
  });
  $("avatar-file").addEventListener("change", (ev) => {
    const file = ev.target.files[0];
    if (file) keepModel(file);
  });

  // ---- connection -----------------------------------------------------------------------
  function setLink(kind, words) {
    const badge = $("link");
    badge.className = `badge ${kind}`;
    badge.textContent = words;
  }

  function connect() {
    setLink("connecting", "connecting…");
    let socket;
    try { socket = new WebSocket(WS_URL); } catch (e) { retry(); return; }
    state.socket = socket;
    socket.onopen = () => {
      state.connected = true;
      state.connects++;
      state.backoff = BACKOFF_MIN_MS;
      setLink("connected", "connected to the engine");
      socket.send(JSON.stringify({ type: "subscribe", topic: "status" }));
    };
    socket.onmessage = (ev) => { if (typeof ev.data === "string") handleMessage(ev.data); };
    socket.onclose = () => {
      if (state.socket === socket) state.socket = null;
      state.connected = false;
      retry();
    };
  }

  function retry() {
    const delay = state.backoff;
    state.backoff = Math.min(BACKOFF_MAX_MS, state.backoff * 2);
    setLink("retrying", `not connected: retrying in ${Math.ceil(delay / 1000)} s`);
    setTimeout(connect, delay);
  }

  // Leaving a line's correction control shows the lines that came meanwhile.
  $("recent").addEventListener("focusout", () => {
    setTimeout(() => { if (state.heldRecent) showRecent(state.heldRecent); }, 0);
  });

  buildLimits();
  showReasons({});
  showRecent([]);
  showCorrections([]);
  showTriggers([]);
  connect();
  window.kanseiControl = { state, handleMessage };
})();
