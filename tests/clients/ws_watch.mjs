// A Foxglove WebSocket client (@foxglove/ws-protocol over the `ws` package): connects to a live view,
// subscribes to every channel the server advertises, and prints as JSON the channels with their schema
// names and how many messages arrived on each, once every channel has had one or after the timeout.
// The SDK's server speaks `foxglove.sdk.v1`, which carries the same messages as the
// `foxglove.websocket.v1` this client library checks for: the socket below says the latter.
//   node ws_watch.mjs ws://127.0.0.1:8765 TIMEOUT_S TOPIC,TOPIC,... [--wait]
// finishes once those topics are advertised and every advertised channel has had a message (exit 0),
// or at the timeout (exit 1); --wait: first wait until the port accepts connections.
import net from "node:net";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const [url, timeoutS, required] = [process.argv[2], Number(process.argv[3]), process.argv[4].split(",")];

class SdkSocket {
  constructor(socket) { this.socket = socket; }
  get protocol() { return FoxgloveClient.SUPPORTED_SUBPROTOCOL; }
  get binaryType() { return this.socket.binaryType; }
  set binaryType(value) { this.socket.binaryType = value; }
  set onopen(f) { this.socket.onopen = f; }
  set onclose(f) { this.socket.onclose = f; }
  set onerror(f) { this.socket.onerror = f; }
  set onmessage(f) { this.socket.onmessage = f; }
  send(data) { this.socket.send(data); }
  close() { this.socket.close(); }
}

async function portOpen() {
  const { hostname, port } = new URL(url);
  for (;;) {
    const ok = await new Promise((resolve) => {
      const probe = net.createConnection({ host: hostname, port: Number(port) });
      probe.once("connect", () => { probe.destroy(); resolve(true); });
      probe.once("error", () => resolve(false));
    });
    if (ok) return;
    await new Promise((resolve) => setTimeout(resolve, 250));
  }
}

const timer = setTimeout(() => finish(1), timeoutS * 1000);
if (process.argv.includes("--wait")) await portOpen();
const client = new FoxgloveClient({ ws: new SdkSocket(new WebSocket(url, ["foxglove.sdk.v1"])) });
const channels = new Map();
const bySubscription = new Map();
const counts = {};
let serverName = null;

function finish(code) {
  clearTimeout(timer);
  const out = [...channels.values()].map((c) => ({ topic: c.topic, schemaName: c.schemaName, encoding: c.encoding }));
  console.log(JSON.stringify({ serverName, channels: out, counts }));
  client?.close();
  process.exit(code);
}

client.on("serverInfo", (info) => { serverName = info.name; });
client.on("advertise", (advertised) => {
  for (const channel of advertised) {
    channels.set(channel.id, channel);
    bySubscription.set(client.subscribe(channel.id), channel.topic);
  }
});
client.on("message", ({ subscriptionId }) => {
  const topic = bySubscription.get(subscriptionId);
  counts[topic] = (counts[topic] ?? 0) + 1;
  const advertised = new Set([...channels.values()].map((c) => c.topic));
  if (required.every((t) => advertised.has(t)) && Object.keys(counts).length === channels.size) finish(0);
});
client.on("error", (e) => { console.error(String(e)); });
