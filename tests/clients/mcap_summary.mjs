// Reads an MCAP file with @mcap/core's stream reader (lz4 through lz4js, zstd through fzstd) and prints, as JSON, its
// channels with their schemas and the number of messages on each; `complete` is false for a file that
// ends before its footer (a recorder killed mid-mission), whose complete chunks are still read.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";
import lz4 from "lz4js";

const reader = new McapStreamReader({
  decompressHandlers: { zstd: (buffer) => decompress(buffer), lz4: (buffer) => lz4.decompress(buffer) },
});
reader.append(readFileSync(process.argv[2]));
const schemas = new Map();
const channels = new Map();
const counts = {};
let profile = null;
for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Header") profile = record.profile;
  else if (record.type === "Schema") schemas.set(record.id, record);
  else if (record.type === "Channel") channels.set(record.id, record);
  else if (record.type === "Message") {
    const topic = channels.get(record.channelId).topic;
    counts[topic] = (counts[topic] ?? 0) + 1;
  }
}
const out = [...channels.values()].map((c) => {
  const schema = schemas.get(c.schemaId);
  return {
    topic: c.topic,
    messageEncoding: c.messageEncoding,
    schemaName: schema?.name ?? null,
    schemaEncoding: schema?.encoding ?? null,
  };
});
console.log(JSON.stringify({ profile, complete: reader.done(), channels: out, counts }));
