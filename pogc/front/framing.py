"""The language server's input, read frame by frame whatever a client gets wrong in its framing.

An LSP client frames each JSON-RPC message with a `Content-Length` header.  A client that counts the
length wrong (in characters instead of bytes, or ten bytes off) leaves pygls's reader waiting for bytes
that never come, or reading the next message's header as a body, for good; a huge length has it
allocate that many bytes.  `Frames` sits between standard input and pygls: it hands pygls only whole,
well-formed frames, and finds where a body really ends without trusting the length alone.

A body is JSON, and JSON cannot hold a header: a raw CR LF is not allowed inside a string, and outside
one `Content-Length` is not JSON.  So a body ends at the next real header line, or where the input
pauses with a whole JSON value read, or at the declared length when that is a whole JSON value.  A frame
that is none of these is dropped with a line on standard error (which an editor shows as the server's
log), and the server goes on with the next; a frame above `MAX_FRAME` bytes is dropped as it arrives,
never held.
"""

from __future__ import annotations

import json
import os
import re
import select
import sys
from typing import BinaryIO

MAX_FRAME = 64 << 20  # bytes of one message: a didChange holds a whole document (4 MB, escaped)
MAX_HEADER = 8 << 10  # bytes of a frame's headers
IDLE = 0.25  # seconds without input after which what was read of a body is taken as it is, if whole JSON
_CHUNK = 1 << 16
_HEADER = re.compile(rb"Content-Length:[ \t]*([0-9]{1,20})[ \t]*\r\n")
_END_OF_HEADERS = b"\r\n\r\n"


def _whole_json(data: bytes) -> bool:
    try:
        return isinstance(json.loads(data), (dict, list))
    except (ValueError, RecursionError):
        return False


class Frames:
    """Standard input as pygls reads it (`readline` for the headers, `read` for the body), made of the
    frames `next_body` finds."""

    def __init__(self, stream: BinaryIO, log=None):
        self.stream = stream
        self.log = log or (lambda text: print(f"pogc lsp: {text}", file=sys.stderr, flush=True))
        try:
            self.fd: int | None = stream.fileno() if os.name == "posix" else None
        except (AttributeError, OSError, ValueError):
            self.fd = None  # not a file descriptor (a test's stream): no pause can be seen, only frames
        self.buffer = bytearray()
        self.ended = False
        self.lines: list[bytes] = []
        self.body = b""

    # ---- what pygls calls ------------------------------------------------------------------

    def readline(self) -> bytes:
        if not self.lines:
            body = self.next_body()
            if body is None:
                return b""
            self.lines, self.body = [b"Content-Length: %d\r\n" % len(body), b"\r\n"], body
        return self.lines.pop(0)

    def read(self, size: int = -1) -> bytes:
        body, self.body = self.body, b""
        return body

    # ---- finding the frames --------------------------------------------------------------------

    def more(self, timeout: float | None) -> str:
        """Read what is there: "data", "idle" (nothing came within `timeout` seconds) or "end"."""
        if self.ended:
            return "end"
        if self.fd is not None:
            ready, _, _ = select.select([self.fd], [], [], timeout)
            if not ready:
                return "idle"
            chunk = os.read(self.fd, _CHUNK)
        else:
            reader = getattr(self.stream, "read1", self.stream.read)
            chunk = reader(_CHUNK)
        if not chunk:
            self.ended = True
            return "end"
        self.buffer += chunk
        return "data"

    def next_body(self) -> bytes | None:
        """The next message's body, or None at the end of the input."""
        while True:
            end = self.buffer.find(_END_OF_HEADERS)
            if end < 0:
                if len(self.buffer) > MAX_HEADER:
                    self.drop_to_header(1, "a frame's headers are longer than 8 KiB")
                elif self.more(None) == "end":
                    return None
                continue
            length = _HEADER.search(bytes(self.buffer[:end + 2]))
            if length is None:
                self.drop(end + 4, "a frame without a Content-Length header")
                continue
            del self.buffer[:end + 4]
            declared = int(length.group(1))
            if declared > MAX_FRAME:
                self.log(f"a frame of {declared:_} bytes is above the bound of {MAX_FRAME:_}: dropped")
                self.skip_to_header()
                continue
            body = self.body_of(declared)
            if body is not None:
                return body
            if self.ended and not self.buffer:
                return None

    def body_of(self, declared: int) -> bytes | None:
        """The body that starts the buffer: at most to the next header, checked against the declared length and
        the input's pauses.  None when it was dropped (or the input ended)."""
        scanned = 0
        while True:
            header = _HEADER.search(self.buffer, max(0, scanned - 32))
            if header is not None:
                end = declared if declared <= header.start() and _whole_json(bytes(self.buffer[:declared])) \
                    else header.start()
                return self.take(end, declared, "the body ends at the next frame")
            scanned = len(self.buffer)
            if scanned >= declared and _whole_json(bytes(self.buffer[:declared])):
                body = bytes(self.buffer[:declared])
                del self.buffer[:declared]
                return body
            if scanned > MAX_FRAME:
                self.log(f"a frame's body runs past {MAX_FRAME:_} bytes: dropped")
                self.buffer.clear()
                self.skip_to_header()
                return None
            status = self.more(IDLE if scanned else None)
            if status == "data":
                continue
            if scanned and _whole_json(bytes(self.buffer).strip()):
                return self.take(len(self.buffer), declared, "the body ends where the input paused")
            if status == "end" or scanned >= declared:
                self.drop(len(self.buffer), "a frame whose body is not JSON")
                return None

    def take(self, end: int, declared: int, why: str) -> bytes | None:
        body = bytes(self.buffer[:end])
        del self.buffer[:end]
        if not _whole_json(body):
            self.log("a frame whose body is not JSON: dropped")
            return None
        if len(body.strip()) != declared:
            self.log(f"a frame declared {declared:_} bytes and held {len(body):_}: {why}, read as it is")
        return body

    def drop(self, end: int, why: str) -> None:
        del self.buffer[:end]
        self.log(f"{why}: dropped")

    def drop_to_header(self, start: int, why: str) -> None:
        header = _HEADER.search(self.buffer, start)
        self.drop(header.start() if header is not None else max(0, len(self.buffer) - 32), why)

    def skip_to_header(self) -> None:
        """Drop input up to the next header line, reading as it comes and keeping none of it."""
        while True:
            header = _HEADER.search(self.buffer)
            if header is not None:
                del self.buffer[:header.start()]
                return
            del self.buffer[:max(0, len(self.buffer) - 32)]  # a header may be split across two reads
            if self.more(None) == "end":
                self.buffer.clear()
                return
