// Drives a Streamer.bot WebSocket server with npm `@streamerbot/client` (Streamer.bot's own
// client library, a third party's implementation of the protocol) and prints one JSON line
// per step. tests/chat/test_streamerbot_peer.py runs it against the test peer to prove the
// peer speaks the protocol the way real Streamer.bot clients expect.
//
//   node client.mjs PORT ENDPOINT PASSWORD SCENARIO
//
// PASSWORD "-" means none. SCENARIO "session": connect (authenticating when a password is
// given), subscribe to chat and redemptions by adding listeners, list actions, run actions
// by name and by id (and an unknown one), then print "ready" and wait for two events the
// test sends. "refused": connect with the given (wrong) password and report the error.
import { StreamerbotClient } from "@streamerbot/client";

const [port, endpoint, password, scenario] = process.argv.slice(2);
const say = (step, value = {}) => console.log(JSON.stringify({ step, ...value }));
const quiet = { debug() {}, verbose() {}, info() {}, warn() {}, error() {}, setLevel() {} };

function client(extra) {
  return new StreamerbotClient({
    host: "127.0.0.1", port: Number(port), endpoint, immediate: false, autoReconnect: false,
    logger: quiet, ...(password === "-" ? {} : { password }), ...extra,
  });
}

async function session() {
  const events = [];
  let wake = null;
  const connected = new Promise((resolve) => {
    const c = client({ onConnect: (info) => resolve([c, info]) });
    c.on("Twitch.ChatMessage", (e) => { events.push(e); wake?.(); });
    c.on("Twitch.RewardRedemption", (e) => { events.push(e); wake?.(); });
    c.connect().catch((e) => say("connectFailed", { message: String(e?.message ?? e) }));
  });
  const [c, info] = await connected;
  say("connected", { name: info.name, version: info.version, authenticated: c.authenticated });
  await new Promise((r) => setTimeout(r, 300)); // listeners subscribe once connected
  const actions = await c.getActions();
  say("actions", { count: actions.count, names: actions.actions.map((a) => a.name) });
  const byName = await c.doAction({ name: "Hug me" }, { from: "npm" });
  say("doActionByName", { status: byName.status });
  const byId = await c.doAction(actions.actions[1].id);
  say("doActionById", { status: byId.status });
  try {
    await c.doAction({ name: "No such action" });
    say("doActionUnknown", { ok: true });
  } catch (e) {
    say("doActionUnknown", { ok: false, message: String(e?.message ?? e) });
  }
  const got = await c.getEvents();
  say("events", { sources: Object.keys(got.events) });
  say("ready");
  while (events.length < 2) await new Promise((r) => { wake = r; });
  for (const e of events) say("event", { source: e.event.source, type: e.event.type, data: e.data });
  await c.disconnect();
}

async function refused() {
  const c = client({ onError: (e) => say("error", { message: String(e?.message ?? e) }),
                     onConnect: () => say("connected") });
  try {
    await c.connect();
  } catch (e) {
    say("connectFailed", { message: String(e?.message ?? e) });
  }
  await new Promise((r) => setTimeout(r, 1500));
  say("state", { authenticated: c.authenticated, ready: c.ready });
  await c.disconnect().catch(() => {});
}

await (scenario === "refused" ? refused() : session());
process.exit(0);
