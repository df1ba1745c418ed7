// Live client nobody at capstep wrote: @foxglove/ws-protocol's FoxgloveClient
// (npm, over the `ws` package) against `capstep launch --foxglove ADDR`.
//
//   node live.mjs ws://127.0.0.1:8765 [N=100] [TIMEOUT_S=60]
//
// Lists the advertised channels; subscribes to /state, /step_plan, /tf and
// /robot_description; decodes every message with the schema the server
// advertised (ROS 2 CDR with @foxglove/rosmsg2-serialization, protobuf with
// protobufjs); checks that the cycle numbers k of /state and /step_plan and
// the stamps of /tf increase, that at least N of each arrive, that the URDF
// arrives, and that the server sends its (sim) time. Prints one JSON
// summary; exit 0 when all hold, 1 otherwise.
import { parse as parseMsg } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import net from "node:net";

import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const url = process.argv[2] ?? "ws://127.0.0.1:8765";
const want = Number(process.argv[3] ?? 100);
const timeoutS = Number(process.argv[4] ?? 60);
// The Foxglove SDK's server speaks foxglove.sdk.v1 (and refuses a client
// that offers only foxglove.websocket.v1).
const SUBPROTOCOLS = ["foxglove.sdk.v1"];
const TOPICS = ["/state", "/step_plan", "/tf", "/robot_description"];

function decoderFor(ch) {
  if (ch.schemaEncoding === "ros2msg" && ch.encoding === "cdr") {
    const r = new MessageReader(parseMsg(ch.schema, { ros2: true }));
    return (view) => r.readMessage(new Uint8Array(view.buffer, view.byteOffset, view.byteLength));
  }
  if (ch.schemaEncoding === "protobuf" && ch.encoding === "protobuf") {
    const bin = Buffer.from(ch.schema, "base64");
    const type = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(bin)).lookupType(
      ch.schemaName,
    );
    return (view) => type.decode(new Uint8Array(view.buffer, view.byteOffset, view.byteLength));
  }
  throw new Error(`${ch.topic}: unexpected encoding ${ch.schemaEncoding} / ${ch.encoding}`);
}

/** Waits until the server accepts TCP connections. */
async function serverUp(deadline) {
  const { hostname, port } = new URL(url);
  for (;;) {
    const up = await new Promise((resolve) => {
      const s = net.connect(Number(port), hostname, () => {
        s.destroy();
        resolve(true);
      });
      s.on("error", () => resolve(false));
    });
    if (up) return;
    if (Date.now() > deadline) throw new Error(`nothing listens on ${url}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

const deadline = Date.now() + timeoutS * 1000;
await serverUp(deadline);
// The client must listen before the socket opens: the server sends its
// serverInfo and advertisements at once.
const ws = new WebSocket(url, SUBPROTOCOLS);
const client = new FoxgloveClient({ ws });
const summary = { url, channels: [], received: {}, errors: [], time_messages: 0, server: null };
const last = {};
const subs = new Map();
let urdfOk = false;
let lastTime = -1n;

client.on("serverInfo", (info) => {
  summary.server = { name: info.name, capabilities: info.capabilities };
});
client.on("time", (t) => {
  const ns = BigInt(t.timestamp);
  if (ns < lastTime) summary.errors.push(`time went back: ${ns} < ${lastTime}`);
  lastTime = ns;
  summary.time_messages += 1;
});
client.on("advertise", (channels) => {
  for (const ch of channels) {
    summary.channels.push({ topic: ch.topic, schema: ch.schemaName, encoding: ch.encoding });
    if (!TOPICS.includes(ch.topic)) continue;
    let decode;
    try {
      decode = decoderFor(ch);
    } catch (e) {
      summary.errors.push(String(e));
      continue;
    }
    const id = client.subscribe(ch.id);
    subs.set(id, { topic: ch.topic, decode });
    summary.received[ch.topic] = 0;
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) return;
  let msg;
  try {
    msg = s.decode(data);
  } catch (e) {
    summary.errors.push(`${s.topic}: does not decode: ${e}`);
    return;
  }
  summary.received[s.topic] += 1;
  let order;
  if (s.topic === "/tf") {
    const ts = msg.transforms[0].timestamp;
    order = BigInt(ts.seconds.toString()) * 1000000000n + BigInt(ts.nanos ?? 0);
    if (msg.transforms.length !== 13) summary.errors.push(`/tf: ${msg.transforms.length} transforms`);
  } else if (s.topic === "/robot_description") {
    urdfOk = typeof msg.data === "string" && msg.data.includes("<robot");
    return;
  } else {
    order = BigInt(msg.header.k);
  }
  if (last[s.topic] !== undefined && order <= last[s.topic]) {
    summary.errors.push(`${s.topic}: ${order} after ${last[s.topic]}`);
  }
  last[s.topic] = order;
});
client.on("error", (e) => summary.errors.push(`client error: ${e?.message ?? e}`));

const done = () =>
  ["/state", "/step_plan", "/tf"].every((t) => (summary.received[t] ?? 0) >= want) && urdfOk;
while (!done() && Date.now() < deadline) {
  await new Promise((r) => setTimeout(r, 100));
}
client.close();
summary.urdf = urdfOk;
summary.last_k = { state: String(last["/state"]), step_plan: String(last["/step_plan"]) };
const ok = done() && summary.errors.length === 0 && summary.time_messages > 0;
summary.ok = ok;
console.log(JSON.stringify(summary));
process.exit(ok ? 0 : 1);
