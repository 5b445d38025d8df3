// Kansei Face viewer: the last chat lines that moved the face.
//
// Self-contained on purpose: it only listens for the "kansei:message" window event that
// viewer.js dispatches with every message from the server (event.detail is the parsed
// message), and fills <ol id="chatlog"> inside <section id="chat">, which stays hidden until
// the first chat line. Chat lines are "analysis" messages from a chat platform or a bot
// (twitch, youtube, kick, trovo, irc, firebot, sammi...: the source is shown beside each
// line); what was typed or sent locally (the control page, OSC, stdin) is not chat.
// Text goes in with textContent only: chat is untrusted input.
(function () {
  "use strict";

  const MAX_LINES = 8;
  const LOCAL_SOURCES = new Set(["ws", "osc", "stdin", "bench"]);
  const MAX_TEXT = 200;
  // A line whose gain is at most this leaves the face calm (streamer.meaning.sentences
  // CALM_GAIN, the bound `kansei evaluate` counts as calm; a test keeps the two equal).
  const CALM_GAIN = 0.25;

  const section = document.getElementById("chat");
  const list = document.getElementById("chatlog");
  if (!section || !list) return;

  function topEmotion(msg) {
    // The emotion that leads the line's mix, if the line moved the face at all.
    const mix = msg.mix && typeof msg.mix === "object" ? msg.mix : null;
    if (!mix || !(Number(msg.gain) > CALM_GAIN)) return "";
    let best = "", value = 0;
    for (const [name, v] of Object.entries(mix)) {
      const x = Number(v);
      if (Number.isFinite(x) && x > value) { best = name; value = x; }
    }
    return best;
  }

  function span(cls, text) {
    const el = document.createElement("span");
    el.className = cls;
    el.textContent = text;
    return el;
  }

  function add(msg) {
    // Only lines that moved the face: a calm line (no emotion, or almost no gain) is not
    // listed — the list says why the face looks as it does.
    const emotion = topEmotion(msg);
    if (!emotion) return;
    const item = document.createElement("li");
    item.className = "chatline";
    item.append(span("chat-source", String(msg.source)));
    item.append(span("chat-user", String(msg.user || "?")));
    const text = String(msg.text || "");
    item.append(span("chat-text", text.length > MAX_TEXT ? text.slice(0, MAX_TEXT) + "…" : text));
    const tag = span("chat-emotion", emotion);
    tag.dataset.emotion = emotion;
    item.append(tag);
    list.prepend(item);
    while (list.children.length > MAX_LINES) list.lastElementChild.remove();
    section.hidden = false;
  }

  window.addEventListener("kansei:message", (event) => {
    const msg = event.detail;
    if (!msg || typeof msg !== "object" || msg.type !== "analysis") return;
    if (typeof msg.source !== "string" || LOCAL_SOURCES.has(msg.source)) return;
    if (msg.id === 0) return; // dropped before analysis (rate, bot, command): not shown here
    try {
      add(msg);
    } catch (err) {
      console.debug("kansei: chat log ignored a malformed line", err.message);
    }
  });
})();
