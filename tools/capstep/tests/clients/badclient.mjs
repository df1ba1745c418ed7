// A bad Foxglove client, for robustness: for DURATION_S seconds, every
// second it connects to the live view, subscribes, sends garbage (random
// binary frames, text that is not JSON, JSON with unknown ops and bad ids,
// an oversized subscribe), and drops the connection mid-stream without a
// close handshake; every other round it also tries a subprotocol the server
// refuses and a raw TCP connection that sends junk instead of a handshake.
//
//   node badclient.mjs ws://127.0.0.1:8765 DURATION_S
//
// Prints how many rounds it made; exit 0 (the run being undisturbed is
// checked from capstep's report: 0 missed deadlines).
import net from "node:net";

import WebSocket from "ws";

const url = process.argv[2] ?? "ws://127.0.0.1:8765";
const seconds = Number(process.argv[3] ?? 10);
const end = Date.now() + seconds * 1000;
const { hostname, port } = new URL(url);
let rounds = 0;
let opened = 0;
let refused = 0;

function junk(n) {
  const b = Buffer.alloc(n);
  for (let i = 0; i < n; i++) b[i] = Math.floor(Math.random() * 256);
  return b;
}

async function round(i) {
  const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
  ws.on("error", () => {});
  await new Promise((resolve) => {
    ws.once("open", () => {
      opened += 1;
      ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 1 }, { id: 2, channelId: 99999 }] }));
      ws.send(junk(64 + Math.floor(Math.random() * 4096)));
      ws.send("{ this is not json");
      ws.send(JSON.stringify({ op: "no-such-op", x: [1, 2, 3] }));
      ws.send(JSON.stringify({ op: "subscribe", subscriptions: Array.from({ length: 2000 }, (_, j) => ({ id: 10 + j, channelId: j })) }));
      ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [1, 2, 3, -1, "x"] }));
      ws.send(Buffer.from([0x01, 0xff, 0xff, 0xff, 0xff]));
      // Mid-stream: let data flow a little, then drop the TCP connection.
      setTimeout(() => {
        ws.terminate();
        resolve();
      }, 150 + Math.floor(Math.random() * 300));
    });
    ws.once("error", resolve);
    ws.once("unexpected-response", () => {
      refused += 1;
      resolve();
    });
  });
  if (i % 2 === 0) {
    // A subprotocol the server refuses (HTTP 400), and junk instead of a handshake.
    const old = new WebSocket(url, ["foxglove.websocket.v1"]);
    old.on("error", () => {});
    old.on("unexpected-response", () => {
      refused += 1;
      old.terminate();
    });
    const s = net.connect(Number(port), hostname, () => {
      s.write(junk(512));
      setTimeout(() => s.destroy(), 50);
    });
    s.on("error", () => {});
  }
}

while (Date.now() < end) {
  const started = Date.now();
  await round(rounds);
  rounds += 1;
  await new Promise((r) => setTimeout(r, Math.max(0, 1000 - (Date.now() - started))));
}
console.log(JSON.stringify({ rounds, opened, refused }));
