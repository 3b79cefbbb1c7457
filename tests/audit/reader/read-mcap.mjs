#!/usr/bin/env node
// An MCAP reader for the deflash recorder's tests, written apart from the recorder and sharing no code
// with it. It reads a recording with @mcap/core's McapIndexedReader over a file-backed IReadable, so the
// Footer, the summary, the Chunk Indexes and the Message Indexes are what find the messages. It then
// decodes every `cdr` message with @foxglove/omgidl-serialization's MessageReader, built from the
// recorded `omgidl` schema text (root definition = schema name), and prints one JSON document.
//
//   node read-mcap.mjs FILE.mcap [--library-only]
//
// stdout: {"profile","library","channels":[{"id","topic","schema_name","schema_encoding","message_encoding",
//          "metadata","message_count"}],"messages":[{"channel","sequence","log_time_ns","publish_time_ns","data"}]}
// Messages come in the indexed reader's order: by log time across chunks.
// In data: u64/i64 values are decimal strings; typed arrays (sequence<octet>, sequence<double>, double[16], ...)
// are {"bytes_length": n, "fnv1a64": "<16 hex>"} over their bytes as little-endian values; NaN and
// +/-Infinity, which JSON cannot hold, are the strings "NaN", "Infinity" and "-Infinity"; other numbers
// are JSON numbers and enums are their integer values.
// Checked besides decoding, each a failure: a summary exists (Footer summary_start != 0) with Statistics and,
// when there are messages, Chunk Indexes; the summary, data-section and chunk CRCs; the messages reached
// through the indexes agree with the Statistics' counts and with a front-to-back read of the file. Chunks
// may be uncompressed or zstd; any other compression fails.
// stderr: a listing of the schemas and channels. Exits 1 with a message naming what failed (the channel
// and the message's index for a decode failure) on any problem.
//
// XCDR2 and this MessageReader: @foxglove/omgidl-serialization 1.0.3 reads the DHEADER of every
// @appendable struct in a D_CDR2 stream, but not the DHEADER that XCDR2 puts before a sequence or array
// whose elements are not primitive (structs, strings, enums), which Cyclone DDS writes. The reader
// below adds exactly that (and checks every DHEADER against what was decoded); --library-only uses the
// MessageReader unchanged, which fails on any deflash type holding such a sequence.
import fs from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { CdrReader } from "@foxglove/cdr";
import { crc32Final, crc32Init, crc32Update } from "@foxglove/crc";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import * as zstd from "@foxglove/wasm-zstd";

class Failure extends Error {}
const fail = (message) => {
  throw new Failure(message);
};

// ---- file-backed IReadable -------------------------------------------------------------------------

class FileReadable {
  constructor(handle, size) {
    this.handle = handle;
    this.fileSize = size;
  }
  static async open(path) {
    const handle = await fs.open(path, "r");
    const { size } = await handle.stat();
    return new FileReadable(handle, BigInt(size));
  }
  async size() {
    return this.fileSize;
  }
  async read(offset, length) {
    if (offset < 0n || length < 0n || offset + length > this.fileSize) {
      fail(`read of ${length} bytes at offset ${offset} is outside the file (${this.fileSize} bytes)`);
    }
    const buffer = new Uint8Array(Number(length));
    let done = 0;
    while (done < buffer.byteLength) {
      const { bytesRead } = await this.handle.read(buffer, done, buffer.byteLength - done, Number(offset) + done);
      if (bytesRead === 0) fail(`unexpected end of file at offset ${Number(offset) + done}`);
      done += bytesRead;
    }
    return buffer;
  }
  async close() {
    await this.handle.close();
  }
}

// ---- chunk decompression ---------------------------------------------------------------------------

async function decompressHandlers() {
  await zstd.isLoaded;
  return {
    zstd: (buffer, decompressedSize) => {
      const out = zstd.decompress(buffer, Number(decompressedSize));
      if (BigInt(out.byteLength) !== decompressedSize) {
        fail(`zstd chunk decompressed to ${out.byteLength} bytes, the chunk says ${decompressedSize}`);
      }
      return new Uint8Array(out.buffer, out.byteOffset, out.byteLength);
    },
  };
}

// ---- CDR decoding ----------------------------------------------------------------------------------

const PRIMITIVE_ELEMENT_TYPES = new Set([
  "bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64",
]);

// A sequence or array field whose elements are not primitive: XCDR2 (DDS-XTypes 1.3, 7.4.3.5.3) puts a
// DHEADER before it. Cyclone DDS 0.10.2 counts structs, unions, strings and enums as non-primitive.
function collectionHasDHeader(field) {
  return (
    field.isArray === true &&
    (field.isComplex === true || field.enumType != undefined || !PRIMITIVE_ELEMENT_TYPES.has(field.type))
  );
}

function delimitedType(definition) {
  const annotations = definition.annotations ?? {};
  return "appendable" in annotations || "mutable" in annotations;
}

function readDHeaderAhead(reader) {
  reader.align(4);
  return { size: reader.view.getUint32(reader.offset, reader.littleEndian), start: reader.offset + 4 };
}

// MessageReader plus the XCDR2 collection DHEADER, and a check of every DHEADER against the bytes decoded.
// readAggregatedType and readMemberFieldValue are MessageReader's own (private in its TypeScript, plain
// methods in its JavaScript); both are checked to exist below.
class Xcdr2MessageReader extends MessageReader {
  readMessage(buffer) {
    const reader = new CdrReader(buffer);
    const kind = reader.kind;
    const known = [0x00, 0x01, 0x02, 0x03, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b];
    if (!known.includes(kind)) fail(`unknown encapsulation kind 0x${kind.toString(16).padStart(4, "0")}`);
    const message = this.readAggregatedType(this.rootDefinition, reader, {
      usesDelimiterHeader: reader.usesDelimiterHeader,
      usesMemberHeader: reader.usesMemberHeader,
    });
    // What may follow the sample: the padding to a multiple of 4 that RTPS records in the options' low bits.
    const trailing = buffer.byteLength - reader.offset;
    if (trailing < 0 || trailing > 3) {
      fail(`decoding used ${reader.offset} bytes of a ${buffer.byteLength}-byte sample`);
    }
    return message;
  }

  readAggregatedType(definition, reader, options, knownTypeSize) {
    if (!(options.usesDelimiterHeader && knownTypeSize == undefined && delimitedType(definition))) {
      return super.readAggregatedType(definition, reader, options, knownTypeSize);
    }
    const { size, start } = readDHeaderAhead(reader);
    const value = super.readAggregatedType(definition, reader, options, knownTypeSize);
    if (reader.offset !== start + size) {
      fail(`the DHEADER of ${definition.name} at byte ${start - 4} gives ${size} bytes, its members took ${reader.offset - start}`);
    }
    return value;
  }

  readMemberFieldValue(field, reader, emHeaderOptions, childOptions) {
    if (!reader.isCDR2 || !collectionHasDHeader(field)) {
      return super.readMemberFieldValue(field, reader, emHeaderOptions, childOptions);
    }
    if (emHeaderOptions.readMemberHeader) {
      fail(`field ${field.name} of ${emHeaderOptions.parentName}: collections in @mutable types (PL_CDR2) are not supported`);
    }
    const size = reader.dHeader();
    const start = reader.offset;
    const value = super.readMemberFieldValue(field, reader, emHeaderOptions, childOptions);
    if (reader.offset !== start + size) {
      fail(`the DHEADER of field ${field.name} of ${emHeaderOptions.parentName} at byte ${start - 4} gives ${size} bytes, its elements took ${reader.offset - start}`);
    }
    return value;
  }
}

for (const method of ["readAggregatedType", "readMemberFieldValue"]) {
  if (typeof MessageReader.prototype[method] !== "function") {
    throw new Error(`@foxglove/omgidl-serialization's MessageReader has no ${method}: not the version this reader was written for`);
  }
}

// ---- JSON conversion -------------------------------------------------------------------------------

// FNV-1a, 64 bits, in two 32-bit halves (BigInt per byte would be far too slow for point clouds).
function fnv1a64(bytes) {
  let hi = 0xcbf29ce4;
  let lo = 0x84222325;
  for (let i = 0; i < bytes.length; i++) {
    lo = (lo ^ bytes[i]) >>> 0;
    // (hi:lo) * 0x100000001b3 mod 2^64 = (hi:lo) * 0x1b3 + (lo << 40); lo << 40 adds lo << 8 to the high word.
    const t = lo * 0x1b3; // < 2^41: exact in a double
    hi = (Math.imul(hi, 0x1b3) + (lo << 8) + Math.floor(t / 0x100000000)) >>> 0;
    lo = t >>> 0;
  }
  return hi.toString(16).padStart(8, "0") + lo.toString(16).padStart(8, "0");
}

function toJson(value) {
  if (typeof value === "bigint") return value.toString();
  if (typeof value === "number") {
    if (Number.isFinite(value)) return value;
    return Number.isNaN(value) ? "NaN" : value > 0 ? "Infinity" : "-Infinity";
  }
  if (ArrayBuffer.isView(value)) {
    const bytes = new Uint8Array(value.buffer, value.byteOffset, value.byteLength);
    return { bytes_length: bytes.byteLength, fnv1a64: fnv1a64(bytes) };
  }
  if (Array.isArray(value)) return value.map(toJson);
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [key, member] of Object.entries(value)) out[key] = toJson(member);
    return out;
  }
  return value;
}

// ---- reading ---------------------------------------------------------------------------------------

function hex4(n) {
  return `0x${n.toString(16).padStart(4, "0")}`;
}

// Counts the messages of every channel by reading the file front to back, without the indexes, so that
// messages the indexes leave out are noticed.
async function countSequentially(path, handlers) {
  const counts = new Map();
  const reader = new McapStreamReader({ decompressHandlers: handlers, validateCrcs: true });
  const handle = await fs.open(path, "r");
  try {
    const piece = 1 << 22;
    for (let offset = 0; ; ) {
      const buffer = new Uint8Array(piece);
      const { bytesRead } = await handle.read(buffer, 0, piece, offset);
      if (bytesRead === 0) break;
      offset += bytesRead;
      reader.append(buffer.subarray(0, bytesRead));
      for (let record; (record = reader.nextRecord()); ) {
        if (record.type === "Message") counts.set(record.channelId, (counts.get(record.channelId) ?? 0) + 1);
      }
    }
  } finally {
    await handle.close();
  }
  if (!reader.done()) fail(`reading front to back, the file ends inside a record or before the closing magic`);
  return counts;
}

async function dataSectionCrc(readable, end) {
  let crc = crc32Init();
  const piece = 1n << 24n;
  for (let offset = 0n; offset < end; offset += piece) {
    const length = end - offset < piece ? end - offset : piece;
    crc = crc32Update(crc, await readable.read(offset, length));
  }
  return crc32Final(crc);
}

async function main(argv) {
  const args = argv.filter((a) => !a.startsWith("--"));
  const flags = new Set(argv.filter((a) => a.startsWith("--")));
  for (const flag of flags) if (flag !== "--library-only") fail(`unknown option ${flag}`);
  if (args.length !== 1) fail("usage: node read-mcap.mjs FILE.mcap [--library-only]");
  const path = args[0];
  const Reader = flags.has("--library-only") ? MessageReader : Xcdr2MessageReader;

  const handlers = await decompressHandlers();
  const readable = await FileReadable.open(path);
  try {
    let mcap;
    try {
      mcap = await McapIndexedReader.Initialize({ readable, decompressHandlers: handlers });
    } catch (error) {
      fail(`${path}: not a complete, indexed MCAP file: ${error.message}`);
    }
    if (mcap.footer.summaryStart === 0n) fail(`${path}: the file has no summary section`);
    if (mcap.statistics == undefined) fail(`${path}: the summary has no Statistics record`);
    const stats = mcap.statistics;
    if (stats.messageCount > 0n && mcap.chunkIndexes.length === 0) {
      fail(`${path}: the Statistics count ${stats.messageCount} messages but the summary has no Chunk Index`);
    }
    if (BigInt(mcap.chunkIndexes.length) !== BigInt(stats.chunkCount)) {
      fail(`${path}: the summary has ${mcap.chunkIndexes.length} Chunk Indexes, its Statistics say ${stats.chunkCount} chunks`);
    }
    if (mcap.dataSectionCrc != undefined) {
      const crc = await dataSectionCrc(readable, mcap.dataEndOffset);
      if (crc !== mcap.dataSectionCrc) fail(`${path}: data section CRC ${crc} != the Data End's ${mcap.dataSectionCrc}`);
    }

    for (const schema of [...mcap.schemasById.values()].sort((a, b) => a.id - b.id)) {
      process.stderr.write(`schema ${schema.id}: ${schema.name} (${schema.encoding}, ${schema.data.byteLength} bytes)\n`);
    }
    const decoders = new Map();
    const bySchema = new Map();
    const channels = [...mcap.channelsById.values()].sort((a, b) => a.id - b.id);
    for (const channel of channels) {
      const schema = mcap.schemasById.get(channel.schemaId);
      process.stderr.write(`channel ${channel.id}: ${channel.topic} (${channel.messageEncoding}) schema ${channel.schemaId} ${schema?.name ?? "?"}\n`);
      if (schema == undefined) fail(`channel ${channel.topic} (id ${channel.id}): its schema ${channel.schemaId} is not in the summary`);
      if (schema.encoding !== "omgidl") fail(`channel ${channel.topic}: schema encoding "${schema.encoding}", not "omgidl"`);
      if (channel.messageEncoding !== "cdr") fail(`channel ${channel.topic}: message encoding "${channel.messageEncoding}", not "cdr"`);
      if (!bySchema.has(schema.id)) {
        let text;
        try {
          text = new TextDecoder("utf-8", { fatal: true }).decode(schema.data);
        } catch {
          fail(`schema ${schema.name} (id ${schema.id}): its data is not UTF-8`);
        }
        try {
          bySchema.set(schema.id, new Reader(schema.name, parseIDL(text)));
        } catch (error) {
          fail(`schema ${schema.name} (id ${schema.id}) of channel ${channel.topic}: ${error.message}`);
        }
      }
      decoders.set(channel.id, bySchema.get(schema.id));
    }

    const counts = new Map(channels.map((c) => [c.id, 0]));
    const messages = [];
    for await (const message of mcap.readMessages({ validateCrcs: true })) {
      const channel = mcap.channelsById.get(message.channelId);
      if (channel == undefined) fail(`message on channel id ${message.channelId}, which the summary does not have`);
      const index = counts.get(channel.id);
      counts.set(channel.id, index + 1);
      let data;
      try {
        if (message.data.byteLength < 4) fail(`${message.data.byteLength} bytes: no encapsulation header`);
        data = toJson(decoders.get(channel.id).readMessage(message.data));
      } catch (error) {
        const kind = message.data.byteLength >= 2 ? hex4((message.data[0] << 8) | message.data[1]) : "none";
        fail(
          `decode failed: channel ${channel.topic} (id ${channel.id}), message index ${index} on that channel ` +
            `(#${messages.length} in the file, sequence ${message.sequence}, log_time_ns ${message.logTime}, ` +
            `${message.data.byteLength} bytes, encapsulation ${kind}): ${error.message}`,
        );
      }
      messages.push({
        channel: channel.topic,
        sequence: message.sequence,
        log_time_ns: message.logTime.toString(),
        publish_time_ns: message.publishTime.toString(),
        data,
      });
    }

    if (BigInt(messages.length) !== stats.messageCount) {
      fail(`the indexes gave ${messages.length} messages, the Statistics say ${stats.messageCount}`);
    }
    for (const [id, count] of stats.channelMessageCounts) {
      if (BigInt(counts.get(id) ?? -1) !== count) {
        fail(`channel id ${id}: the indexes gave ${counts.get(id) ?? "no"} messages, the Statistics say ${count}`);
      }
    }
    const sequential = await countSequentially(path, handlers);
    for (const channel of channels) {
      if ((sequential.get(channel.id) ?? 0) !== counts.get(channel.id)) {
        fail(`channel ${channel.topic}: ${sequential.get(channel.id) ?? 0} messages front to back, ${counts.get(channel.id)} through the indexes`);
      }
    }

    const document = {
      profile: mcap.header.profile,
      library: mcap.header.library,
      channels: channels.map((c) => ({
        id: c.id,
        topic: c.topic,
        schema_name: mcap.schemasById.get(c.schemaId).name,
        schema_encoding: mcap.schemasById.get(c.schemaId).encoding,
        message_encoding: c.messageEncoding,
        metadata: Object.fromEntries([...c.metadata.entries()].sort(([a], [b]) => (a < b ? -1 : a > b ? 1 : 0))),
        message_count: counts.get(c.id),
      })),
      messages,
    };
    return JSON.stringify(document) + "\n";
  } finally {
    await readable.close();
  }
}

main(process.argv.slice(2)).then(
  (text) => process.stdout.write(text),
  (error) => {
    process.stderr.write(`read-mcap: ${error instanceof Failure ? error.message : error.stack ?? error}\n`);
    process.exitCode = 1;
  },
);
