// Kansei Face viewer, VRM face style: the streamer's own VRM model (0.x or 1.0), drawn with
// three.js + three-vrm (web_viewer/vendor, loaded only when a model is shown), driven by the
// frames. The server evaluates its avatar rig (the same rig files as the VMC output, see
// streamer/rigs) and sends the values in each frame's "avatar" field, so the mapping has one
// source; this page only applies them by name, turns the head and eyes and breathes.
// Docs: docs/streaming/vrm.md.
"use strict";

const query = new URLSearchParams(window.location.search);
const TRANSPARENT = ["1", "true", "yes", "on"].includes((query.get("transparent") || "").toLowerCase());
const TOKEN = query.get("token");
// framing -> [camera height from the head bone, distance] in metres (full: the whole model).
const FRAMINGS = { face: [0.0, 0.8], bust: [-0.2, 1.4], full: [null, null] };
const FRAMING = Object.hasOwn(FRAMINGS, query.get("framing") || "") ? query.get("framing") : "bust";
const AVATAR_FROM_URL = query.get("avatar");
const DEG = Math.PI / 180;
// VRM 0.x preset names (the vrm0 rig) -> three-vrm's names (VRM 1.0 presets).
const ALIASES = {
  Joy: "happy", Angry: "angry", Sorrow: "sad", Fun: "relaxed", Surprised: "surprised",
  A: "aa", I: "ih", U: "ou", E: "ee", O: "oh", Blink: "blink", Blink_L: "blinkLeft",
  Blink_R: "blinkRight", LookUp: "lookUp", LookDown: "lookDown", LookLeft: "lookLeft",
  LookRight: "lookRight", Neutral: "neutral",
};
// Render pacing: the frame's cost is averaged; over budget the page renders less often
// (60 -> 30 -> 15 -> 10 fps), never freezes, and climbs back when there is room.
const INTERVALS = [0, 1000 / 30, 1000 / 15, 1000 / 10];
const SLOW_MS = 14;
// ?fps=N caps the render rate (1-60): on a machine that also encodes the stream, a
// steady 30 or 20 leaves the encoder its share.
const FPS_CAP = Math.min(60, Math.max(1, Number(query.get("fps")) || 60));
const MIN_INTERVAL = FPS_CAP >= 60 ? 0 : 1000 / FPS_CAP;
const FAST_MS = 5;

const $ = (id) => document.getElementById(id);
const avatar = {
  state: {
    loaded: false, name: null, version: null, message: "", error: null,
    renderFps: 0, renderMs: 0, level: 0, frames: 0,
  },
  expressions: {},   // expression name -> the value applied in the last render
  morphs: null,      // () -> {target name: influence}, for tests
  show: null,
};
window.kanseiAvatar = avatar;

function say(text, isError) {
  avatar.state.message = text;
  avatar.state.error = isError ? text : null;
  const el = $("avatar-message");
  if (el) {
    el.textContent = text;
    el.classList.toggle("error", Boolean(isError));
  }
  const alert = $("avatar-alert");
  if (alert) {
    alert.textContent = isError ? text : "";
    alert.hidden = !isError;
  }
}

// ---- the scene ------------------------------------------------------------------------------
let lib = null;
let scene = null;
let camera = null;
let renderer = null;
let canvas = null;
let vrm = null;
let bones = null;
let names = null;  // rig parameter name -> expression name on this model, or "" (none)
let latest = null; // the last frame's "avatar" values
let motion = null; // the last frame's head and gaze

async function loadLib() {
  if (lib) return lib;
  const THREE = await import("three");
  const { GLTFLoader } = await import("three/addons/loaders/GLTFLoader.js");
  const VRM = await import("@pixiv/three-vrm");
  lib = { THREE, GLTFLoader, VRM };
  return lib;
}

function setupScene() {
  const { THREE } = lib;
  canvas = document.createElement("canvas");
  canvas.id = "avatar";
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", "your VRM avatar");
  $("face").after(canvas);
  new ResizeObserver(() => { sizeDirty = true; }).observe(canvas);
  renderer = new THREE.WebGLRenderer({ canvas, alpha: true, antialias: false, powerPreference: "low-power" });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 1.5));
  renderer.setClearColor(0x1b1f27, TRANSPARENT ? 0 : 1);
  scene = new THREE.Scene();
  camera = new THREE.PerspectiveCamera(30, 1, 0.05, 50);
  const light = new THREE.DirectionalLight(0xffffff, Math.PI);
  light.position.set(1, 1.5, 2);
  scene.add(light, new THREE.AmbientLight(0xffffff, 0.6));
  const scratch = {
    euler: new THREE.Euler(0, 0, 0, "YXZ"), quat: new THREE.Quaternion(),
    v: new THREE.Vector3(), size: new THREE.Vector2(),
  };
  return scratch;
}

let scratch = null;

function frame(cameraRect) {
  // Framing from the model's own head height, so any model's size fits.
  const { THREE } = lib;
  const head = vrm.humanoid.getNormalizedBoneNode("head");
  const at = head ? head.getWorldPosition(scratch.v).clone() : new THREE.Vector3(0, 1.4, 0);
  const [dy, distance] = FRAMINGS[FRAMING];
  if (dy === null) {
    const height = at.y + 0.25;
    camera.position.set(0, height / 2, (height / 2) / Math.tan(15 * DEG) * 1.1);
    camera.lookAt(0, height / 2, 0);
  } else {
    camera.position.set(at.x, at.y + dy + 0.03, at.z + distance);
    camera.lookAt(at.x, at.y + dy + 0.03, at.z);
  }
  camera.aspect = cameraRect.width / Math.max(1, cameraRect.height);
  camera.updateProjectionMatrix();
}

// Measured only when the canvas changes size (a ResizeObserver), not every frame: the loop
// allocates nothing of its own.
let sizeDirty = true;

function resize() {
  if (!sizeDirty) return;
  sizeDirty = false;
  const rect = canvas.getBoundingClientRect();
  const w = Math.max(1, Math.round(rect.width));
  const h = Math.max(1, Math.round(rect.height));
  const size = renderer.getSize(scratch.size);
  if (size.x !== w || size.y !== h) {
    renderer.setSize(w, h, false);
    frame(rect);
  }
}

async function show(name, buffer) {
  say(`loading ${name}…`, false);
  try {
    await loadLib();
  } catch (err) {
    say(`kansei: cannot load three.js from web_viewer/vendor (${err.message}) — reinstall kansei-face`, true);
    return false;
  }
  const { GLTFLoader, VRM } = lib;
  if (!scratch) scratch = setupScene();
  const loader = new GLTFLoader();
  loader.register((parser) => new VRM.VRMLoaderPlugin(parser));
  let gltf;
  try {
    gltf = await loader.parseAsync(buffer, "");
  } catch (err) {
    say(`kansei: ${name} could not be read as a VRM model (${err.message})`, true);
    return false;
  }
  const model = gltf.userData.vrm;
  if (!model || !model.humanoid) {
    say(`kansei: ${name} is not a VRM model (no VRMC_vrm or VRM extension) — export it as .vrm from VRoid Studio or UniVRM`, true);
    return false;
  }
  if (vrm) {
    scene.remove(vrm.scene);
    VRM.VRMUtils.deepDispose(vrm.scene);
  }
  const version = model.meta && model.meta.metaVersion === "0" ? "0.x" : "1.0";
  if (version === "0.x") VRM.VRMUtils.rotateVRM0(model);  // 0.x faces -Z; 1.0 faces +Z
  VRM.VRMUtils.removeUnnecessaryVertices(gltf.scene);
  model.scene.traverse((o) => { o.frustumCulled = false; });
  vrm = model;
  scene.add(vrm.scene);
  names = new Map();
  bones = {
    head: vrm.humanoid.getNormalizedBoneNode("head"),
    neck: vrm.humanoid.getNormalizedBoneNode("neck"),
    chest: vrm.humanoid.getNormalizedBoneNode("chest") || vrm.humanoid.getNormalizedBoneNode("spine"),
  };
  for (const key of Object.keys(avatar.expressions)) delete avatar.expressions[key];
  vrm.update(0);
  frame(canvas.getBoundingClientRect());
  sizeDirty = true;
  Object.assign(avatar.state, { loaded: true, name, version });
  document.body.classList.add("avatar");
  if (window.kanseiViewer) window.kanseiViewer.state.avatar = true;
  say(`showing ${name} (VRM ${version})`, false);
  return true;
}
avatar.show = show;
avatar.model = () => vrm;

avatar.morphs = () => {
  const out = {};
  if (!vrm) return out;
  vrm.scene.traverse((o) => {
    if (!o.morphTargetDictionary || !o.morphTargetInfluences) return;
    for (const [target, index] of Object.entries(o.morphTargetDictionary)) {
      out[target] = Math.max(out[target] || 0, o.morphTargetInfluences[index]);
    }
  });
  return out;
};

// A point of the model (metres, the model's space) -> CSS pixels in the page: tests and
// embedding pages find the mouth or the eyes with it.
avatar.project = (x, y, z) => {
  if (!vrm) return null;
  const v = new lib.THREE.Vector3(x, y, z).project(camera);
  const rect = canvas.getBoundingClientRect();
  return [rect.left + (v.x + 1) / 2 * rect.width, rect.top + (1 - v.y) / 2 * rect.height];
};

// The head bone's turn (degrees of yaw) and the eyes' yaw and pitch, for tests.
avatar.bone = (name) => {
  const node = vrm && vrm.humanoid.getNormalizedBoneNode(name);
  return node ? new lib.THREE.Euler().setFromQuaternion(node.quaternion, "YXZ").y / DEG : null;
};
avatar.lookAt = () => (vrm && vrm.lookAt ? [vrm.lookAt.yaw, vrm.lookAt.pitch] : null);

// The rig's name for a parameter -> this model's expression (or "" when it has none).
function expressionName(param) {
  let name = names.get(param);
  if (name !== undefined) return name;
  const manager = vrm.expressionManager;
  // Perfect-sync clips are spelt JawOpen (VMC, the arkit rig) or jawOpen (ARKit) by models.
  const candidates = [param, ALIASES[param], param.charAt(0).toLowerCase() + param.slice(1)];
  name = "";
  for (const c of candidates) {
    if (c && manager && manager.getExpression(c)) { name = c; break; }
  }
  if (names.size < 1024) names.set(param, name);  // bounded like the rig itself
  return name;
}

function finite(value, low, high) {
  return typeof value === "number" && Number.isFinite(value) ? Math.min(high, Math.max(low, value)) : 0;
}

function apply(t) {
  const manager = vrm.expressionManager;
  if (latest && manager) {
    for (const param in latest) {
      const name = expressionName(param);
      if (!name) continue;
      const value = finite(latest[param], 0, 1);
      manager.setValue(name, value);
      avatar.expressions[name] = value;
    }
  }
  const head = motion ? motion.head : null;
  const gaze = motion ? motion.gaze : null;
  const yaw = head ? finite(head.yaw, -90, 90) : 0;
  const pitch = head ? finite(head.pitch, -90, 90) : 0;
  const roll = head ? finite(head.roll, -90, 90) : 0;
  // The neck takes a third of the turn, the head the rest (a turn from the head alone
  // looks stiff). +yaw: to the avatar's left; +pitch: up.
  if (bones.neck) {
    bones.neck.quaternion.setFromEuler(scratch.euler.set(-pitch * DEG / 3, yaw * DEG / 3, -roll * DEG / 3));
  }
  if (bones.head) {
    const share = bones.neck ? 2 / 3 : 1;
    bones.head.quaternion.setFromEuler(scratch.euler.set(-pitch * DEG * share, yaw * DEG * share, -roll * DEG * share));
  }
  if (bones.chest) {
    // Idle breathing: a slow rise of the chest, ~15 breaths a minute.
    bones.chest.quaternion.setFromEuler(scratch.euler.set(Math.sin(t * 2 * Math.PI / 4) * 1.2 * DEG, 0, 0));
  }
  if (vrm.lookAt && gaze) {
    vrm.lookAt.yaw = finite(gaze.yaw, -90, 90);
    vrm.lookAt.pitch = -finite(gaze.pitch, -90, 90);
  }
}

let last = null;
let lastRender = -Infinity;
let cost = 0;
let countStart = 0;
let counted = 0;

function loop(now) {
  window.requestAnimationFrame(loop);
  if (!vrm) return;
  const interval = Math.max(INTERVALS[avatar.state.level], MIN_INTERVAL);
  if (now - lastRender < interval - 1) return;
  const dt = last === null ? 0 : Math.min(0.1, (now - last) / 1000);
  last = now;
  lastRender = now;
  const start = performance.now();
  try {
    resize();
    apply(now / 1000);
    vrm.update(dt);  // expressions, lookAt, spring bones (hair), constraints
    renderer.render(scene, camera);
  } catch (err) {
    console.debug("kansei: avatar render failed", err.message);
  }
  const spent = performance.now() - start;
  cost = cost * 0.9 + spent * 0.1;
  avatar.state.renderMs = cost;
  avatar.state.frames++;
  if (cost > SLOW_MS && avatar.state.level < INTERVALS.length - 1) { avatar.state.level++; cost = SLOW_MS / 2; }
  else if (cost < FAST_MS && avatar.state.level > 0) { avatar.state.level--; cost = SLOW_MS / 2; }
  counted++;
  if (now - countStart >= 1000) {
    avatar.state.renderFps = Math.round((counted * 1000) / (now - countStart));
    countStart = now;
    counted = 0;
  }
}

// ---- where the model comes from -----------------------------------------------------------
function onMessage(ev) {
  const msg = ev.detail;
  if (msg.type === "frame") {
    if (msg.avatar && typeof msg.avatar === "object") latest = msg.avatar;
    motion = msg;
  } else if (msg.type === "hello") {
    const server = msg.avatar && typeof msg.avatar === "object" ? msg.avatar : null;
    const wanted = AVATAR_FROM_URL;
    if (started) return;
    // A model kept in the user's config directory (avatars/NAME.vrm), served by the server.
    const keptOnServer = Array.isArray(msg.avatars) && msg.avatars.includes(wanted);
    if (keptOnServer && !(server && wanted === server.name)) {
      started = true;
      fetchServer({ name: wanted, url: `/avatar/${wanted}.vrm` });
      return;
    }
    if (wanted && wanted !== "server" && !(server && wanted === server.name)) {
      say(`kansei: no kept avatar '${wanted}' on this server — drop its .vrm file on the page first (it is kept in your config folder's avatars/)`, true);
      return;
    }
    if (!wanted && (!server || query.get("face"))) return;
    if (!server) { say("kansei: this server has no avatar — start it with kansei serve --avatar model.vrm", true); return; }
    started = true;
    fetchServer(server);
  }
}

let started = false;

async function fetchServer(server) {
  const url = TOKEN ? `${server.url}?token=${encodeURIComponent(TOKEN)}` : server.url;
  try {
    const r = await fetch(url);
    if (!r.ok) throw new Error(`HTTP ${r.status}: ${(await r.text()).trim()}`);
    await show(server.name, await r.arrayBuffer());
  } catch (err) {
    say(`kansei: cannot load the server's avatar (${err.message})`, true);
  }
}

async function fromFile(file) {
  say(`sending ${file.name} to Kansei Face…`, false);
  const kept = await window.kanseiUpload.upload(file);
  if (kept.error) { say(kept.error, true); return; }
  started = true;
  if (await show(kept.name, kept.buffer)) {
    const url = new URL(window.location.href);
    url.searchParams.set("avatar", kept.name);
    window.history.replaceState(null, "", url);
    say(`showing ${kept.name}; kept in your config folder (avatars/${kept.name}.vrm): ?avatar=${kept.name} shows it again`, false);
  }
}

window.addEventListener("kansei:message", onMessage);
// A module runs after the page's classic scripts: the server's hello may have come first.
const heard = window.kanseiViewer && window.kanseiViewer.state.hello;
if (heard) onMessage({ detail: heard });
window.addEventListener("dragover", (ev) => { ev.preventDefault(); });
window.addEventListener("drop", (ev) => {
  ev.preventDefault();
  const file = ev.dataTransfer && ev.dataTransfer.files[0];
  if (file) fromFile(file);
});
const input = $("avatar-file");
if (input) input.addEventListener("change", () => { if (input.files[0]) fromFile(input.files[0]); });
window.requestAnimationFrame(loop);
