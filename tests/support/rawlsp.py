"""A JSON-RPC client of `pogc lsp` that writes its frames by hand, as a careless editor would: below pygls's
own client, so that a frame's `Content-Length` can be wrong."""

from __future__ import annotations

import io
import json
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path


def frame(message: dict, delta: int = 0, in_characters: bool = False) -> bytes:
    """A message framed with its length, `delta` bytes off, or counted in characters."""
    body = json.dumps(message, ensure_ascii=False).encode("utf-8")
    length = len(body.decode("utf-8")) if in_characters else len(body)
    return b"Content-Length: %d\r\n\r\n" % (length + delta) + body


class RawServer:
    """`pogc lsp` in a subprocess; everything it writes is read as it comes (a full pipe would stall it)."""

    def __init__(self, root: Path | None = None, args: tuple[str, ...] = ()):
        self.process = subprocess.Popen([sys.executable, "-m", "pogc", "lsp", *args], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.answers: queue.Queue = queue.Queue()
        self.notifications: list[dict] = []
        threading.Thread(target=self._drain, daemon=True).start()
        self.next_id = 1
        self.request("initialize", {"capabilities": {}, "processId": None,
                                    "rootUri": root.resolve().as_uri() if root else None,
                                    "workspaceFolders": [{"uri": root.resolve().as_uri(), "name": "w"}]
                                    if root else None})
        self.send({"jsonrpc": "2.0", "method": "initialized", "params": {}})

    def _drain(self) -> None:
        data = b""
        stream = self.process.stdout
        assert stream is not None
        while True:
            chunk = os.read(stream.fileno(), 1 << 16)
            if not chunk:
                return
            data += chunk
            while b"\r\n\r\n" in data:
                head, rest = data.split(b"\r\n\r\n", 1)
                length = int(head.split(b"Content-Length:")[1].split(b"\r\n")[0])
                if len(rest) < length:
                    break
                message, data = json.loads(rest[:length]), rest[length:]
                if "id" in message and "method" not in message:
                    self.answers.put(message)
                else:
                    self.notifications.append(message)

    def write(self, data: bytes) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(data)
        self.process.stdin.flush()

    def send(self, message: dict, **framing) -> None:
        self.write(frame(message, **framing))

    def request(self, method: str, params: dict, timeout: float = 60) -> dict:
        """The answer to a request (its result or its error), waited for."""
        ident, self.next_id = self.next_id, self.next_id + 1
        self.send({"jsonrpc": "2.0", "id": ident, "method": method, "params": params})
        while True:
            answer = self.answers.get(timeout=timeout)
            if answer.get("id") == ident:
                return answer

    def open(self, path: Path, text: str | None = None) -> str:
        uri = path.resolve().as_uri()
        self.send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
            "uri": uri, "languageId": "pog", "version": 1, "text": path.read_text() if text is None else text}}})
        return uri

    def close(self) -> str:
        """Stop the server; what it wrote on standard error."""
        self.process.kill()
        _, err = self.process.communicate(timeout=30)
        return err.decode("utf-8", "replace")


class Chunked(io.RawIOBase):
    """Bytes arriving `size` at a time from a stream that is no file descriptor (so a pause is never seen): the
    server's reader fed as a slow pipe would feed it."""

    def __init__(self, data: bytes, size: int):
        self.data, self.size = data, size

    def read1(self, n: int = -1) -> bytes:
        piece, self.data = self.data[:self.size], self.data[self.size:]
        return piece

    def fileno(self) -> int:
        raise OSError("not a file")
