// Independent reader of a capstep log in Node: @mcap/core (the MCAP library
// Foxglove itself uses) with @mcap/support's decompressors, the ROS 2 decoder
// @foxglove/rosmsg + @foxglove/rosmsg2-serialization for ros2msg/cdr channels
// and protobufjs for the protobuf ones (the Foxglove SDK's schemas).
//
//   node files.mjs LOG.mcap REFERENCE.jsonl
//
// Decodes every message of every channel with its advertised schema, and
// compares the floats of every capstep message bit for bit with the
// reference the logger wrote from the bus samples (CAPSTEP_LOG_REFERENCE:
// one JSON line per message, {topic, k, floats: [16 hex digits each]}).
// Prints one JSON summary; exit 1 on any decode error or mismatch.
import { readFileSync } from "node:fs";
import { open } from "node:fs/promises";

import { parse as parseMsg } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const [logPath, refPath] = process.argv.slice(2);
if (!logPath || !refPath) {
  console.error("usage: node files.mjs LOG.mcap REFERENCE.jsonl");
  process.exit(2);
}

const view = new DataView(new ArrayBuffer(8));
/** The IEEE 754 bits of a JS number, as 16 hex digits. */
export function bitsOf(x) {
  view.setFloat64(0, x, true);
  return view.getBigUint64(0, true).toString(16).padStart(16, "0");
}

/** The float leaves of a decoded ROS 2 message, in field order (by definition). */
function floatsOf(defs, typeName, msg, out, path = "") {
  const fields = defs.get(typeName);
  for (const f of fields) {
    if (f.isConstant) continue;
    const v = msg[f.name];
    const p = path ? `${path}.${f.name}` : f.name;
    // Index a typed array directly: copying it into a plain Array (Array.from)
    // would let V8 canonicalize NaN payloads.
    const n = f.isArray ? v.length : 1;
    for (let i = 0; i < n; i++) {
      const x = f.isArray ? v[i] : v;
      const q = f.isArray ? `${p}[${i}]` : p;
      if (f.isComplex) floatsOf(defs, f.type, x, out, q);
      else if (f.type === "float64" || f.type === "float32") out.push([q, bitsOf(x)]);
    }
  }
  return out;
}

const reference = new Map();
for (const line of readFileSync(refPath, "utf8").split("\n")) {
  if (!line) continue;
  const r = JSON.parse(line);
  if (!reference.has(r.topic)) reference.set(r.topic, []);
  reference.get(r.topic).push(r);
}

const handle = await open(logPath, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers: await loadDecompressHandlers(),
});

// One decoder per channel, from its own schema.
const decoders = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  const text = new TextDecoder().decode(schema.data);
  const capstep = schema.name.startsWith("capstep/msg/");
  if (schema.encoding === "ros2msg" && ch.messageEncoding === "cdr") {
    const defs = parseMsg(text, { ros2: true });
    const byName = new Map(defs.map((d) => [d.name ?? "", d.definitions]));
    const root = defs[0].name ?? "";
    const r = new MessageReader(defs);
    decoders.set(id, {
      topic: ch.topic,
      schema: schema.name,
      decode: (bytes) => r.readMessage(bytes),
      floats: capstep ? (msg) => floatsOf(byName, root, msg, []) : undefined,
      k: (msg) => (msg.header ? Number(msg.header.k) : null),
    });
  } else if (schema.encoding === "protobuf" && ch.messageEncoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(schema.data);
    const type = protobuf.Root.fromDescriptor(set).lookupType(schema.name);
    decoders.set(id, { topic: ch.topic, schema: schema.name, decode: (b) => type.decode(b) });
  } else {
    console.error(`${ch.topic}: unexpected encoding ${schema.encoding} / ${ch.messageEncoding}`);
    process.exit(1);
  }
}

const counts = {};
const position = new Map();
const mismatches = [];
let compared = 0;
let floats = 0;
let decodedAll = 0;
let lastTf = -1n;
for await (const m of reader.readMessages()) {
  const d = decoders.get(m.channelId);
  let msg;
  try {
    msg = d.decode(m.data);
  } catch (e) {
    mismatches.push(`${d.topic}: message ${m.sequence} does not decode: ${e}`);
    continue;
  }
  decodedAll += 1;
  counts[d.topic] = (counts[d.topic] ?? 0) + 1;
  if (d.topic === "/tf") {
    // Transforms come in time order, each with the 13 links.
    // google.protobuf.Timestamp: seconds (int64), nanos.
    const ts = msg.transforms[0].timestamp;
    const t = BigInt(ts.seconds.toString()) * 1000000000n + BigInt(ts.nanos ?? 0);
    if (t <= lastTf) mismatches.push(`/tf: time ${t} after ${lastTf}`);
    lastTf = t;
  }
  if (!d.floats) continue;
  const i = position.get(d.topic) ?? 0;
  position.set(d.topic, i + 1);
  const want = (reference.get(d.topic) ?? [])[i];
  if (!want) {
    mismatches.push(`${d.topic} message ${i}: not in the reference`);
    continue;
  }
  const got = d.floats(msg);
  const k = d.k(msg);
  compared += 1;
  floats += got.length;
  if (want.k !== k) {
    mismatches.push(`${d.topic} message ${i}: k ${k}, reference ${want.k}`);
    continue;
  }
  const bad = got.findIndex(([, b], j) => b !== want.floats[j]);
  if (bad >= 0 || got.length !== want.floats.length) {
    const j = bad >= 0 ? bad : Math.min(got.length, want.floats.length);
    mismatches.push(`${d.topic} k ${k}: ${got[j]?.[0]} bits ${got[j]?.[1]}, reference ${want.floats[j]}`);
  }
}
await handle.close();
for (const [topic, refs] of reference) {
  const n = position.get(topic) ?? 0;
  if (n < refs.length) mismatches.push(`${topic}: ${refs.length - n} reference messages not in the log`);
}
const summary = {
  reader: "@mcap/core 2.2.2 + @foxglove/rosmsg2-serialization 3.1.0 + protobufjs 7.6.6",
  decoded: decodedAll,
  counts,
  compared_messages: compared,
  compared_floats: floats,
  mismatch_count: mismatches.length,
  mismatches: mismatches.slice(0, 20),
};
console.log(JSON.stringify(summary));
process.exit(mismatches.length === 0 && compared > 0 ? 0 : 1);
