#!/usr/bin/env python3
"""Independent reader of a log that may not be finalized (a killed logger, a
full disk): the Python `mcap` package's StreamReader, which reads records in
file order and needs no summary or footer, with chunk CRCs checked. Every
message is decoded by its schema (`mcap-ros2-support`, `mcap-protobuf-support`).

Prints one JSON object: `messages` per topic, `last_k` (the last cycle of
each capstep cycle topic), `last_t` (the log time of the last message, s),
`chunks` read whole, `footer` (the file has one) and `end` (why reading
stopped: "footer", or the exception at the truncation).

Exit status 1 when a message does not decode, or nothing could be read.
"""
import json
import sys

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory


def main():
    factories = [Ros2DecoderFactory(), ProtobufDecoderFactory()]
    schemas, channels, decoders = {}, {}, {}
    messages, last_k = {}, {}
    last_t = None
    chunks = 0
    footer = False
    end = "footer"

    def on(record):
        nonlocal last_t, footer
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            ch = channels[record.channel_id]
            schema = schemas.get(ch.schema_id)
            if ch.id not in decoders:
                decoders[ch.id] = next(
                    (d for f in factories if (d := f.decoder_for(ch.message_encoding, schema))),
                    None,
                )
            decode = decoders[ch.id]
            if decode is None:
                raise ValueError(f"{ch.topic}: no decoder for {ch.message_encoding}")
            decoded = decode(record.data)
            messages[ch.topic] = messages.get(ch.topic, 0) + 1
            header = getattr(decoded, "header", None)
            k = getattr(header, "k", None)
            if isinstance(k, int):
                last_k[ch.topic] = k
            last_t = record.log_time * 1e-9 if last_t is None else max(last_t, record.log_time * 1e-9)
        elif isinstance(record, Footer):
            footer = True

    with open(sys.argv[1], "rb") as f:
        reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    # A chunk's records count only once the whole chunk is read.
                    inner = breakup_chunk(record, validate_crc=True)
                    chunks += 1
                    for r in inner:
                        on(r)
                else:
                    on(record)
        except EndOfFile:
            end = "end of file"
        except Exception as e:  # a torn record at the end of the file
            end = f"{type(e).__name__}: {e}"
    print(
        json.dumps(
            {
                "messages": messages,
                "last_k": last_k,
                "last_t": last_t,
                "chunks": chunks,
                "footer": footer,
                "end": end,
            }
        )
    )
    if not messages:
        sys.exit(1)


if __name__ == "__main__":
    main()
