// Read an MCAP file with Foxglove's TypeScript libraries and print a JSON summary.
//
// usage: node read_mcap.mjs [--stream] FILE.mcap
//        node read_mcap.mjs --serve
//
// With --serve, each line of standard input is a request {"path": FILE, "stream": bool}
// and each answer one line of standard output, in order, until standard input ends: one
// process reads every file of a test session instead of one Node start-up per file. A
// request that fails outside the readers is answered {"fatal": message}.
//
// The indexed reader (footer, summary and chunk indexes) is tried first; a file that has
// no valid footer (a writer killed mid-run) is read with the streaming reader instead.
// With --stream, only the streaming reader reads the file (complete: it reached the end
// magic).
// Every message is decoded with @foxglove/rosmsg2-serialization from the schema text in
// the file. Output: {reader, complete, indexedError, profile, library, topics: {topic:
// {count, schema, schemaEncoding, messageEncoding, metadata, firstLogTime, lastLogTime,
// first}}, metadata: [{name, metadata}], errors: [...]}. Typed arrays are printed as
// arrays; see plain() for 64-bit integers.

import { readFile, open } from 'node:fs/promises';
import { createInterface } from 'node:readline';

import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { FileHandleReadable } from '@mcap/nodejs';
import { loadDecompressHandlers } from '@mcap/support';
import { parse } from '@foxglove/rosmsg';
import { MessageReader } from '@foxglove/rosmsg2-serialization';

// A bigint beyond 2**53 (log times in ns since the epoch) is printed as {bigint: 'digits'}.
function plain(value) {
  if (typeof value === 'bigint') {
    const number = Number(value);
    return Number.isSafeInteger(number) ? number : { bigint: value.toString() };
  }
  if (ArrayBuffer.isView(value)) {
    return Array.from(value, plain);
  }
  if (Array.isArray(value)) {
    return value.map(plain);
  }
  if (value !== null && typeof value === 'object') {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

class Summary {
  constructor() {
    this.result = { topics: {}, metadata: [], errors: [] };
    this.schemas = new Map();
    this.channels = new Map();
  }

  addSchema(schema) {
    this.schemas.set(schema.id, schema);
  }

  addChannel(channel) {
    const schema = this.schemas.get(channel.schemaId);
    const topic = {
      count: 0,
      schema: schema ? schema.name : null,
      schemaEncoding: schema ? schema.encoding : null,
      messageEncoding: channel.messageEncoding,
      metadata: Object.fromEntries(channel.metadata),
      firstLogTime: null,
      lastLogTime: null,
      first: null,
    };
    let reader = null;
    try {
      const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
      reader = new MessageReader(definitions);
    } catch (error) {
      this.result.errors.push(`${channel.topic}: schema: ${error.message}`);
    }
    this.channels.set(channel.id, { topic, reader, name: channel.topic });
    this.result.topics[channel.topic] = topic;
  }

  addMessage(message) {
    const channel = this.channels.get(message.channelId);
    if (!channel) {
      this.result.errors.push(`message on unknown channel ${message.channelId}`);
      return;
    }
    const { topic, reader, name } = channel;
    if (!reader) {
      return;
    }
    let decoded;
    try {
      decoded = reader.readMessage(message.data);
    } catch (error) {
      this.result.errors.push(`${name}: decode: ${error.message}`);
      return;
    }
    const logTime = plain(message.logTime);
    topic.count += 1;
    if (topic.first === null) {
      topic.first = plain(decoded);
      topic.firstLogTime = logTime;
    }
    topic.lastLogTime = logTime;
  }
}

async function readIndexed(path, summary) {
  const handle = await open(path, 'r');
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers: await loadDecompressHandlers(),
    });
    summary.result.profile = reader.header.profile;
    summary.result.library = reader.header.library;
    for (const schema of reader.schemasById.values()) {
      summary.addSchema(schema);
    }
    for (const channel of reader.channelsById.values()) {
      summary.addChannel(channel);
    }
    for await (const message of reader.readMessages()) {
      summary.addMessage(message);
    }
    for await (const metadata of reader.readMetadata()) {
      summary.result.metadata.push({
        name: metadata.name, metadata: Object.fromEntries(metadata.metadata),
      });
    }
  } finally {
    await handle.close();
  }
}

async function readStream(path, summary) {
  const reader = new McapStreamReader({ decompressHandlers: await loadDecompressHandlers() });
  reader.append(await readFile(path));
  for (let record; (record = reader.nextRecord());) {
    switch (record.type) {
      case 'Header':
        summary.result.profile = record.profile;
        summary.result.library = record.library;
        break;
      case 'Schema':
        summary.addSchema(record);
        break;
      case 'Channel':
        if (!summary.channels.has(record.id)) {
          summary.addChannel(record);
        }
        break;
      case 'Message':
        summary.addMessage(record);
        break;
      case 'Metadata':
        summary.result.metadata.push({
          name: record.name, metadata: Object.fromEntries(record.metadata),
        });
        break;
      default:
        break;
    }
  }
  return reader.done();
}

async function summarize(path, streamOnly) {
  let summary = new Summary();
  if (!streamOnly) {
    try {
      await readIndexed(path, summary);
      summary.result.reader = 'indexed';
      summary.result.complete = true;
      return summary.result;
    } catch (error) {
      summary = new Summary();
      summary.result.indexedError = error.message;
    }
  }
  try {
    summary.result.complete = await readStream(path, summary);
    summary.result.reader = 'stream';
  } catch (streamError) {
    summary.result.errors.push(`stream reader: ${streamError.message}`);
  }
  return summary.result;
}

async function serve() {
  for await (const line of createInterface({ input: process.stdin, crlfDelay: Infinity })) {
    let answer;
    try {
      const request = JSON.parse(line);
      answer = await summarize(request.path, Boolean(request.stream));
    } catch (error) {
      answer = { fatal: error.stack || String(error) };
    }
    process.stdout.write(JSON.stringify(answer) + '\n');
  }
}

async function main() {
  if (process.argv[2] === '--serve') {
    await serve();
    return;
  }
  const streamOnly = process.argv[2] === '--stream';
  const path = process.argv[streamOnly ? 3 : 2];
  process.stdout.write(JSON.stringify(await summarize(path, streamOnly)) + '\n');
}

await main();
// Exit now: a decompression handler's pending work must not keep the process alive after
// the result is written (seen as a hang under load, also when the exit waited for a write
// callback). On Linux a write to a pipe or a file is synchronous (Node's process.stdout
// documentation), so the result is already out.
process.exit(0);
