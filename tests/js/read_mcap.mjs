// Reads an MCAP file with Foxglove's own library (@mcap/core), CRCs checked, and prints what it
// found as JSON: per topic the count, first and last log time, sequences and schema; the
// attachments; and, for a file that is whole, the same counts again through the file's index.
// A file cut short is read as far as the library reads it, and the error it stopped at reported.
// With `--image SEQ OUT`, the sensor_msgs/msg/Image message of that sequence is decoded here from
// its CDR bytes: its fields go into the JSON, its pixel data to OUT. With `--messages TOPIC OUT`,
// every message of TOPIC goes to OUT as a JSON line: its times, sequence and data in base64
// (`--times TOPIC OUT`: the same without the data).
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";
import { readFileSync, writeFileSync } from "node:fs";

const decompressHandlers = { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) };
const bytes = readFileSync(process.argv[2]);
const imageArg = process.argv.indexOf("--image");
const imageSequence = imageArg > 0 ? Number(process.argv[imageArg + 1]) : -1;
const withData = process.argv.indexOf("--messages") > 0;
const messagesArg = withData ? process.argv.indexOf("--messages") : process.argv.indexOf("--times");
const messagesTopic = messagesArg > 0 ? process.argv[messagesArg + 1] : null;
const messageLines = [];
const out = { topics: {}, attachments: [], stream_error: null, indexed: null, image: null };

// sensor_msgs/msg/Image in CDR: the encapsulation header, then each field aligned to its size
// counted from the end of that header.
function decodeImage(data) {
  const view = new DataView(data.buffer, data.byteOffset, data.byteLength);
  if (data[0] !== 0 || data[1] !== 1) throw new Error("not little-endian CDR");
  let at = 4;
  const align = (n) => { at += (n - ((at - 4) % n)) % n; };
  const u32 = () => { align(4); const v = view.getUint32(at, true); at += 4; return v; };
  const str = () => { const n = u32(); const s = Buffer.from(data.subarray(at, at + n - 1)).toString(); at += n; return s; };
  align(4);
  const sec = view.getInt32(at, true); at += 4;
  const nanosec = u32();
  const frame_id = str();
  const height = u32(), width = u32();
  const encoding = str();
  const is_bigendian = data[at]; at += 1;
  const step = u32();
  const n = u32();
  return { stamp_ns: (BigInt(sec) * 1000000000n + BigInt(nanosec)).toString(), frame_id, height, width, encoding,
           is_bigendian, step, data: data.subarray(at, at + n) };
}
const channels = new Map();
const schemas = new Map();

const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
try {
  for (let r; (r = stream.nextRecord()); ) {
    if (r.type === "Schema") schemas.set(r.id, r.name);
    if (r.type === "Channel") channels.set(r.id, r);
    if (r.type === "Attachment") out.attachments.push(r.name);
    if (r.type !== "Message") continue;
    const c = channels.get(r.channelId);
    const t = (out.topics[c.topic] ??= { count: 0, first_t_ns: null, last_t_ns: null, sequences: [], schema: schemas.get(c.schemaId) ?? "" });
    t.count += 1;
    t.first_t_ns ??= r.logTime.toString();
    t.last_t_ns = r.logTime.toString();
    t.sequences.push(r.sequence);
    if (c.topic === messagesTopic)
      messageLines.push(JSON.stringify({ log_time: r.logTime.toString(), publish_time: r.publishTime.toString(),
                                         sequence: r.sequence, data: withData ? Buffer.from(r.data).toString("base64") : null }));
    if (r.sequence === imageSequence && schemas.get(c.schemaId) === "sensor_msgs/msg/Image") {
      const { data, ...fields } = decodeImage(r.data);
      writeFileSync(process.argv[imageArg + 2], data);
      out.image = { ...fields, data_bytes: data.length, log_time: r.logTime.toString(), publish_time: r.publishTime.toString() };
    }
  }
} catch (e) {
  out.stream_error = String(e.message ?? e);
}
out.stream_done = stream.done();
if (messagesTopic) writeFileSync(process.argv[messagesArg + 2], messageLines.map((l) => l + "\n").join(""));

if (out.stream_done && !out.stream_error) {
  const readable = { size: async () => BigInt(bytes.length), read: async (o, n) => bytes.subarray(Number(o), Number(o + n)) };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const counts = {};
  for await (const m of reader.readMessages()) {
    const topic = reader.channelsById.get(m.channelId).topic;
    counts[topic] = (counts[topic] ?? 0) + 1;
  }
  out.indexed = { counts, chunks: reader.chunkIndexes.length, message_count: Number(reader.statistics?.messageCount ?? -1) };
}
console.log(JSON.stringify(out));
