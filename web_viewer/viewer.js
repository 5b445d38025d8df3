// Kansei Face viewer: draws the latest engine frame at the display's frame rate, shows the
// emotion mix and AU levels, sends text and synthesis parameters, reconnects by itself.
// Protocol: ws://HOST/ws (see README, "WebSocket protocol").
"use strict";

(function () {
  const query = new URLSearchParams(window.location.search);
  const TRANSPARENT = ["1", "true", "yes", "on"].includes((query.get("transparent") || "").toLowerCase());
  // Remote use: the page is opened as /?token=TOKEN and hands the token on to /ws.
  const TOKEN = query.get("token");
  const WS_BASE = query.get("ws") ||
    `${window.location.protocol === "https:" ? "wss" : "ws"}://${window.location.host}/ws`;
  const WS_URL = TOKEN
    ? `${WS_BASE}${WS_BASE.includes("?") ? "&" : "?"}token=${encodeURIComponent(TOKEN)}`
    : WS_BASE;
  const BACKOFF_MIN_MS = 250;
  const BACKOFF_MAX_MS = 8000;
  const DEFAULT_EMOTIONS = ["happiness", "surprise", "fear", "anger", "disgust", "sadness"];
  const DEFAULT_VISEMES = ["A", "I", "U", "E", "O"];
  // ?face=NAME picks a shipped face style: face_model_NAME.json (streamer.face.model.FACES).
  // Without it, the style the server was started with (hello.face) is shown.
  const FACE_FROM_URL = query.get("face");
  const FACE = (FACE_FROM_URL || "default").toLowerCase();
  const FACE_FILE = (name) => (name === "default" ? "face_model.json" : `face_model_${name}.json`);
  const REPLAY_REASON = "replaying a recording — typed words are not sent (stop the replay and run kansei serve to type)";

  const state = {
    model: null,
    au: {},
    emotions: {},
    motion: { head: {}, gaze: {}, visemes: {} },
    live: true,
    face: FACE,
    paramSpec: null,
    auNames: [],
    visemeNames: DEFAULT_VISEMES.slice(),
    emotionNames: DEFAULT_EMOTIONS.slice(),
    fps: null,
    hello: null,
    frames: 0,
    badMessages: 0,
    connected: false,
    connects: 0,
    dirty: true,
    socket: null,
    backoff: BACKOFF_MIN_MS,
    reconnectTimer: null,
    lastAnalysis: null,
    rate: 0,
    avatar: false,
    // The pose last drawn (null: draw the next one whatever it is), and how many frames
    // were drawn and how many left as they were (the same picture: face.js samePicture).
    drawn: null,
    draws: 0,
    kept: 0,
  };

  const $ = (id) => document.getElementById(id);
  const canvas = $("face");
  const ctx = canvas.getContext("2d");
  if (TRANSPARENT) document.body.classList.add("transparent");

  // ---- incoming messages ---------------------------------------------------------------
  function finiteShare(value) {
    return typeof value === "number" && Number.isFinite(value) ? Math.min(1, Math.max(0, value)) : 0;
  }

  function onFrame(msg) {
    if (!msg.au || typeof msg.au !== "object") { state.badMessages++; return; }
    state.au = state.model ? window.KanseiFace.cleanAu(state.model, msg.au) : {};
    const emotions = {};
    const src = msg.emotions && typeof msg.emotions === "object" ? msg.emotions : {};
    for (const name of state.emotionNames) emotions[name] = finiteShare(src[name]);
    state.emotions = emotions;
    const part = (v) => (v && typeof v === "object" && !Array.isArray(v) ? v : {});
    state.motion = { head: part(msg.head), gaze: part(msg.gaze), visemes: part(msg.visemes) };
    state.frames++;
    invalidate();
    countRate();
  }

  // Frames received per second, shown in the status badge (a UI figure, not engine time).
  let rateStart = null, rateFrames = 0;
  function countRate() {
    const now = performance.now();
    if (rateStart === null) rateStart = now;
    rateFrames++;
    if (now - rateStart >= 1000) {
      state.rate = Math.round((rateFrames * 1000) / (now - rateStart));
      rateStart = now;
      rateFrames = 0;
      if (state.connected) setStatus("connected", `${modeWord()} · ${state.rate} fps`);
    }
  }

  function modeWord() { return state.live ? "live" : "replay"; }

  function onHello(msg) {
    // Kept for scripts that start later (avatar.js is a module: on a busy machine it can
    // run after the hello came, and would otherwise never hear it).
    state.hello = msg;
    if (typeof msg.fps === "number") state.fps = msg.fps;
    if (Array.isArray(msg.au_names)) state.auNames = msg.au_names.filter((n) => typeof n === "string");
    if (Array.isArray(msg.emotions)) state.emotionNames = msg.emotions.filter((n) => typeof n === "string");
    if (Array.isArray(msg.visemes)) state.visemeNames = msg.visemes.filter((n) => typeof n === "string");
    setLive(msg.live !== false);
    if (!FACE_FROM_URL && typeof msg.face === "string" && msg.face !== state.face) showFace(msg.face);
    if (Array.isArray(msg.param_spec)) buildParams(msg.param_spec);
    buildBars();
    if (msg.params && typeof msg.params === "object") showParams(msg.params);
  }

  // A replay plays a recording: nothing typed reaches it, so say so instead of ignoring it.
  function setLive(live) {
    state.live = live;
    document.body.classList.toggle("replay", !live);
    for (const el of document.querySelectorAll("#say input, #say button, #params input, #params select")) {
      el.disabled = !live;
    }
    $("say-reason").textContent = live ? "" : REPLAY_REASON;
    $("say-reason").hidden = live;
    if (state.connected) setStatus("connected", modeWord());
  }

  function chips(el, words) {
    el.replaceChildren();
    for (const w of Array.isArray(words) ? words : []) {
      const span = document.createElement("span");
      span.className = "chip";
      span.textContent = String(w);
      el.appendChild(span);
    }
  }

  function onAnalysis(msg) {
    if (msg.id === 0) return; // a line dropped before analysis: the control page lists it
    state.lastAnalysis = msg;
    chips($("understood"), msg.words);
    chips($("unknown"), msg.unknown);
    $("message").textContent = Array.isArray(msg.words) && msg.words.length === 0
      ? "no impression word understood — face stays neutral" : "";
    if (msg.params && typeof msg.params === "object") showParams(msg.params);
  }

  // One entry point for every message, so a test (or a bad server) can feed it anything.
  function handleMessage(data) {
    let msg;
    try {
      msg = JSON.parse(data);
    } catch (err) {
      state.badMessages++;
      console.debug("kansei: ignoring non-JSON message", err.message);
      return;
    }
    if (!msg || typeof msg !== "object") { state.badMessages++; return; }
    // Other scripts (chatlog.js) listen for every message without touching this file.
    window.dispatchEvent(new CustomEvent("kansei:message", { detail: msg }));
    try {
      switch (msg.type) {
        case "frame": onFrame(msg); break;
        case "hello": onHello(msg); break;
        case "analysis": onAnalysis(msg); break;
        case "params": if (msg.params && typeof msg.params === "object") showParams(msg.params); break;
        case "error": $("message").textContent = `${msg.error || "error"}: ${msg.message || ""}`; break;
        default: state.badMessages++;
      }
    } catch (err) {
      // A malformed message must never stop the viewer; count it and move on.
      state.badMessages++;
      console.debug("kansei: ignoring malformed message", err.message);
    }
  }

  // ---- connection ------------------------------------------------------------------------
  function setStatus(kind, text) {
    const el = $("status");
    el.className = `status ${kind}`;
    el.textContent = text;
  }

  function connect() {
    state.reconnectTimer = null;
    setStatus("connecting", "connecting…");
    let socket;
    try {
      socket = new WebSocket(WS_URL);
    } catch (err) {
      console.debug("kansei: cannot open socket", err.message);
      scheduleReconnect();
      return;
    }
    state.socket = socket;
    socket.onopen = () => {
      state.connected = true;
      state.connects++;
      state.backoff = BACKOFF_MIN_MS;
      setStatus("connected", modeWord());
    };
    socket.onmessage = (ev) => handleMessage(ev.data);
    socket.onclose = () => {
      if (state.socket !== socket) return;
      state.connected = false;
      state.socket = null;
      scheduleReconnect();
    };
  }

  function scheduleReconnect() {
    if (state.reconnectTimer !== null) return;
    const delay = state.backoff;
    state.backoff = Math.min(BACKOFF_MAX_MS, state.backoff * 2);
    setStatus("disconnected", `offline — retrying in ${(delay / 1000).toFixed(1)} s`);
    state.reconnectTimer = window.setTimeout(connect, delay);
  }

  function send(obj) {
    if (!state.socket || state.socket.readyState !== WebSocket.OPEN) {
      $("message").textContent = "not connected — message not sent";
      return false;
    }
    state.socket.send(JSON.stringify(obj));
    return true;
  }

  // ---- controls ------------------------------------------------------------------------
  // Built from hello.param_spec (streamer/expression/paramspec.py): plain label first, the
  // paper's symbol as a hint, the help text as the control's description.
  function buildParams(specs) {
    const box = $("param-controls");
    box.replaceChildren();
    const good = specs.filter((p) => p && typeof p === "object" && typeof p.key === "string" && /^[a-z_]+$/.test(p.key));
    state.paramSpec = good;
    for (const p of good) {
      const row = document.createElement("div");
      row.className = "param";
      row.id = `${p.key}-row`;
      const label = document.createElement("label");
      label.htmlFor = p.key;
      label.append(String(p.label || p.key));
      if (p.symbol) {
        const hint = document.createElement("span");
        hint.className = "hint";
        hint.textContent = ` (${p.symbol})`;
        label.appendChild(hint);
      }
      row.appendChild(label);
      let input;
      if (Array.isArray(p.choices)) {
        input = document.createElement("select");
        for (const c of p.choices) {
          const opt = document.createElement("option");
          opt.value = String(c);
          opt.textContent = String(c);
          input.appendChild(opt);
        }
      } else {
        input = document.createElement("input");
        const ranged = typeof p.minimum === "number" && typeof p.maximum === "number" && p.maximum - p.minimum <= 100;
        input.type = ranged && !p.applies_when ? "range" : "number";
        const step = typeof p.step === "number" ? p.step : "any";
        input.step = String(step);
        if (typeof p.minimum === "number") {
          input.min = String(p.exclusive_minimum && typeof p.step === "number" ? p.minimum + p.step : p.minimum);
        }
        if (typeof p.maximum === "number") input.max = String(p.maximum);
        const out = document.createElement("output");
        out.id = `${p.key}-out`;
        out.htmlFor = p.key;
        label.append(" ");
        label.appendChild(out);
        input.addEventListener("input", () => { out.textContent = input.value; });
      }
      input.id = p.key;
      input.name = p.key;
      if (p.default !== null && p.default !== undefined) input.value = String(p.default);
      if (p.help) {
        const help = document.createElement("div");
        help.className = "help";
        help.id = `${p.key}-help`;
        help.textContent = String(p.help);
        input.setAttribute("aria-describedby", help.id);
        row.appendChild(input);
        row.appendChild(help);
      } else {
        row.appendChild(input);
      }
      input.addEventListener("change", sendParams);
      box.appendChild(row);
      const out = $(`${p.key}-out`);
      if (out) out.textContent = input.value;
    }
    updateApplies();
    setLive(state.live);
  }

  // A parameter that only matters with another's value (epsilon with removal=fixed) hides.
  function updateApplies() {
    for (const p of state.paramSpec || []) {
      if (!p.applies_when || typeof p.applies_when !== "object") continue;
      const other = $(p.applies_when.key);
      $(`${p.key}-row`).hidden = !other || other.value !== String(p.applies_when.value);
    }
  }

  function showParams(params) {
    for (const p of state.paramSpec || []) {
      const input = $(p.key);
      const value = params[p.key];
      if (!input || value === null || value === undefined) continue;
      if (typeof value !== "number" && typeof value !== "string") continue;
      input.value = String(value);
      const out = $(`${p.key}-out`);
      if (out) out.textContent = input.value;
    }
    updateApplies();
  }

  function sendParams() {
    updateApplies();
    const params = { type: "params" };
    for (const p of state.paramSpec || []) {
      const input = $(p.key);
      if (!input || $(`${p.key}-row`).hidden) continue;
      if (Array.isArray(p.choices)) params[p.key] = input.value;
      else if (input.value !== "") params[p.key] = Number(input.value);
    }
    send(params);
  }

  $("say").addEventListener("submit", (ev) => {
    ev.preventDefault();
    if (!state.live) { $("message").textContent = REPLAY_REASON; return; }
    const text = $("text").value.trim();
    if (!text) return;
    const intensity = Number($("intensity").value);
    const msg = { type: "text", text };
    if (intensity !== 1) msg.intensity = intensity;
    if ($("speak").checked) msg.speak = true;
    // Cleared once sent, for the next line; kept when not sent, so nothing typed is lost.
    if (send(msg)) $("text").value = "";
  });
  $("intensity").addEventListener("input", () => {
    $("intensity-out").textContent = Number($("intensity").value).toFixed(1);
  });

  // ---- bars ------------------------------------------------------------------------------
  const bars = { emotions: {}, au: {}, visemes: {} };

  // AU names and FACS descriptions come from the face model (web_viewer/face_model*.json).
  function auLabel(name) {
    const action = state.model && state.model.aus ? state.model.aus[name] : null;
    return action && typeof action.name === "string"
      ? { text: `${name} ${action.name.toLowerCase()}`, description: String(action.facs || "") }
      : { text: name, description: "" };
  }

  function makeBars(container, names, store, describe) {
    container.replaceChildren();
    for (const key of Object.keys(store)) delete store[key];
    for (const name of names) {
      const row = document.createElement("div");
      row.className = "bar";
      row.innerHTML = '<span class="name"></span><span class="track"><span class="fill"></span></span><span class="value"></span>';
      const label = describe ? describe(name) : { text: name, description: "" };
      row.querySelector(".name").textContent = label.text;
      const track = row.querySelector(".track");
      track.setAttribute("role", "meter");
      track.setAttribute("aria-label", label.text);
      track.setAttribute("aria-valuemin", "0");
      track.setAttribute("aria-valuemax", "100");
      track.setAttribute("aria-valuenow", "0");
      if (label.description) {
        row.title = label.description;
        const desc = document.createElement("span");
        desc.className = "sr-only";
        desc.id = `desc-${container.id}-${name}`;
        desc.textContent = label.description;
        row.appendChild(desc);
        track.setAttribute("aria-describedby", desc.id);
      }
      row.dataset.name = name;
      container.appendChild(row);
      store[name] = { fill: row.querySelector(".fill"), value: row.querySelector(".value"), track, last: -1 };
    }
  }

  function buildBars() {
    const auNames = state.auNames.length ? state.auNames : Object.keys(state.model ? state.model.aus : {});
    makeBars($("emotion-bars"), state.emotionNames, bars.emotions);
    makeBars($("au-bars"), auNames, bars.au, auLabel);
    makeBars($("viseme-bars"), state.visemeNames, bars.visemes);
  }

  function updateBars(store, values) {
    for (const [name, bar] of Object.entries(store)) {
      const v = finiteShare(values[name]);
      const pct = Math.round(v * 100);
      if (pct === bar.last) continue;
      bar.last = pct;
      bar.fill.style.width = `${pct}%`;
      bar.value.textContent = `${pct}`;
      bar.track.setAttribute("aria-valuenow", String(pct));
    }
  }

  // ---- drawing ---------------------------------------------------------------------------
  // An animation frame is asked for only when there is something to draw (a frame came, the
  // face or the canvas's size changed): an open viewer that redrew on every display frame
  // cost a browser source ~0.08 of a core with nothing to show.
  let drawAsked = false;
  function invalidate() {
    state.dirty = true;
    if (drawAsked) return;
    drawAsked = true;
    window.requestAnimationFrame(tick);
  }

  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const rect = canvas.getBoundingClientRect();
    const w = Math.max(1, Math.round(rect.width * dpr));
    const h = Math.max(1, Math.round(rect.height * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;  // which clears it
      canvas.height = h;
      state.dirty = true;
      state.drawn = null;
    }
  }

  function tick() {
    drawAsked = false;
    resize();
    if (!state.model || !state.dirty) return;
    state.dirty = false;
    try {
      // A VRM avatar (avatar.js) draws on its own canvas: the 2-D face rests.
      if (!state.avatar) drawFace();
    } catch (err) {
      console.debug("kansei: draw failed", err.message);
    }
    if (!TRANSPARENT) {
      updateBars(bars.emotions, state.emotions);
      updateBars(bars.au, state.au);
      updateBars(bars.visemes, state.motion.visemes);
      showHead();
    }
  }

  function drawFace() {
    const F = window.KanseiFace;
    const posed = F.pose(state.model, state.au, state.motion);
    if (F.samePicture(posed, state.drawn, F.scaleOf(canvas, state.model))) {
      state.kept++;
      return;
    }
    F.drawPose(ctx, state.model, posed, TRANSPARENT ? null : state.model.background);
    state.drawn = posed;
    state.draws++;
  }

  function showHead() {
    const h = window.KanseiFace.cleanAngles(state.motion.head, ["yaw", "pitch", "roll"]);
    const g = window.KanseiFace.cleanAngles(state.motion.gaze, ["yaw", "pitch"]);
    const text = `head yaw ${h.yaw.toFixed(0)}° pitch ${h.pitch.toFixed(0)}° roll ${h.roll.toFixed(0)}°`
      + ` · eyes ${g.yaw.toFixed(0)}° ${g.pitch.toFixed(0)}°`;
    if ($("pose").textContent !== text) $("pose").textContent = text;
  }

  function loadFace(name) {
    const file = /^[a-z0-9_-]{1,40}$/.test(name) ? FACE_FILE(name) : null;
    if (!file) return Promise.reject(new Error(`bad face name ${JSON.stringify(name)}`));
    return fetch(file).then((r) => {
      if (!r.ok) throw new Error(`${file}: HTTP ${r.status}`);
      return r.json();
    });
  }

  // An unknown face name falls back to the default face, with a word why.
  function showFace(name) {
    state.face = name;
    return loadFace(name)
      .catch((err) => {
        if (name === "default") throw err;
        $("message").textContent = `no face style '${name}' (${err.message}); showing the default face`;
        state.face = "default";
        return loadFace("default");
      })
      .then((model) => {
        if (state.face !== name && state.face !== "default") return;  // a newer choice won
        state.model = model;
        state.au = window.KanseiFace.cleanAu(model, {});
        buildBars();
        state.drawn = null;
        invalidate();
      })
      .catch((err) => { $("message").textContent = `cannot load the face model: ${err.message}`; });
  }
  showFace(FACE);

  // The canvas's box changes with the window and the panel; the pixel ratio with the zoom
  // (which Chromium and Firefox announce as a resize).
  window.addEventListener("resize", invalidate);
  if (typeof ResizeObserver === "function") new ResizeObserver(invalidate).observe(canvas);
  invalidate();
  connect();

  // For tests and embedding pages.
  window.kanseiViewer = { state, handleMessage, wsUrl: WS_URL, transparent: TRANSPARENT };
})();
