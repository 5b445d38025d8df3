// Kansei Face: a dropped .vrm model sent to this page's own server (POST /api/avatar), which
// checks it and keeps it in the user's config directory (avatars/NAME.vrm) for ?avatar=NAME.
// Used by the viewer (avatar.js) and the control page (control.js); nothing is sent anywhere
// else. The server's checks are the ones that count (adapters/avatars.py); the page only
// refuses a file over the size limit before reading it. Docs: docs/streaming/vrm.md.
"use strict";

(() => {
  // adapters/avatars.py AVATAR_MAX_BYTES
  const MAX_BYTES = 64 * 1024 * 1024;

  function tooLarge(file) {
    if (file.size <= MAX_BYTES) return null;
    return `kansei: ${file.name} is ${(file.size / 1048576).toFixed(0)} MB; a VRM model may be at most ${MAX_BYTES / 1048576} MB — reduce its textures (VRoid Studio: export with a smaller texture atlas)`;
  }

  // -> {name, url, buffer} once kept, or {error: "kansei: ..."} (the server's own line).
  async function upload(file) {
    const problem = tooLarge(file);
    if (problem) return { error: problem };
    const buffer = await file.arrayBuffer();
    const token = new URLSearchParams(window.location.search).get("token");
    const headers = { "Content-Type": "model/gltf-binary" };
    if (token) headers.Authorization = `Bearer ${token}`;
    let answer;
    try {
      const r = await fetch(`/api/avatar?name=${encodeURIComponent(file.name)}`,
                            { method: "POST", headers, body: buffer });
      answer = await r.json();
      if (!r.ok) return { error: answer.message || `kansei: the server refused the model (HTTP ${r.status})` };
    } catch (err) {
      return { error: `kansei: cannot send the model to Kansei Face (${err.message}) — is kansei serve running?` };
    }
    return { name: answer.name, url: answer.url, buffer };
  }

  window.kanseiUpload = { upload, MAX_BYTES };
})();
