"""Fuzz cases for the surfaces of the fourth hostile pass (#47): the language server's frames, unit strings,
and damaged run cards.  Each case is drawn from a seeded `random.Random` (reproduced from its seed alone) and
answered with a `fuzzing.Outcome`: "ok", "error" (a clean, positioned PogError) or "crash"."""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import re
import time
import traceback
from pathlib import Path

from support.fuzzing import FILE, Outcome, _positioned
from support.rawlsp import Chunked

ROOT = Path(__file__).resolve().parents[2]
# Python's words, which a message of pogc's never quotes (`Fraction(1, 0)`, `KeyError: 'ohm'`)
_PYTHON_WORDS = re.compile(r"\b(?:[A-Z][a-z]+)+Error\b|Fraction\(|Traceback|EiB")

# ---- the language server's frames --------------------------------------------------------------------

_TEXTS = ("model m\n", "Ω µ °", "Content-Length: 12\\r\\n\\r\\n", "\\u0000", "\r\n" * 3, "{", "}", '"', "x" * 5000)


def frames_case(rng: random.Random) -> list[tuple[dict, str]]:
    """Messages, each with how it is framed: right, a few bytes off, counted in characters, a huge length, no
    header, or garbage after it.  The last message is always framed right: the reader must reach it."""
    messages = []
    for k in range(rng.randint(1, 6)):
        text = "".join(rng.choice(_TEXTS) for _ in range(rng.randint(0, 4)))
        message = {"jsonrpc": "2.0", "id": k, "method": "m", "params": {"text": text}}
        framing = rng.choice(("right", "right", "plus", "minus", "characters", "huge", "headerless", "garbage"))
        messages.append((message, framing))
    messages.append(({"jsonrpc": "2.0", "id": 99, "method": "last", "params": {}}, "right"))
    return messages


def _framed(message: dict, framing: str, rng: random.Random) -> bytes:
    body = json.dumps(message, ensure_ascii=False).encode("utf-8")
    length = {"plus": len(body) + rng.randint(1, 40), "minus": max(0, len(body) - rng.randint(1, 40)),
              "characters": len(body.decode("utf-8")), "huge": 10 ** rng.randint(9, 18)}.get(framing, len(body))
    if framing == "headerless":
        return body + b"\r\n"
    frame = b"Content-Length: %d\r\n\r\n" % length + body
    return frame + (b"garbage \x00\xff" * rng.randint(1, 4) if framing == "garbage" else b"")


def run_frames_case(messages: list[tuple[dict, str]], seed: int = 0) -> Outcome:
    """The frames through the server's reader: it must end, return only whole messages that were sent, and
    read the last one."""
    from pogc.front.framing import Frames

    start = time.monotonic()
    rng = random.Random(seed)
    data = b"".join(_framed(m, framing, rng) for m, framing in messages)
    sent = [json.dumps(m, ensure_ascii=False).encode("utf-8") for m, _ in messages]
    try:
        frames = Frames(Chunked(data, rng.choice((1, 3, 64, 1 << 16))), log=lambda text: None)
        read = []
        for _ in range(4 * len(messages) + 8):  # a bound: each message gives at most its two header lines
            line = frames.readline()
            if line == b"":
                break
            if line == b"\r\n":
                read.append(frames.read())
        else:
            return Outcome("crash", time.monotonic() - start, "the reader did not reach the end of its input")
    except Exception:  # noqa: BLE001 - any exception is a finding
        return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    stranger = [body for body in read if body.strip() not in sent]
    if stranger:
        return Outcome("crash", time.monotonic() - start, f"a body that was not sent: {stranger[0][:200]!r}")
    if not read or read[-1].strip() != sent[-1]:
        return Outcome("crash", time.monotonic() - start, "the last message, framed right, was not read")
    return Outcome("ok", time.monotonic() - start)


# ---- unit strings ------------------------------------------------------------------------------------

_UNIT_TOKENS = ("ohm", "kohm", "m", "s", "kg", "A", "K", "mol", "V", "Pa", "bar", "rpm", "deg", "degC", "1", "0",
                "2", "-1", "-0", "0.5", "1e400", "1e3", "999999", "^", "**", "*", "/", "(", ")", " ", "nan", "inf",
                "NaN", "µ", "Ω", "%", "°", "e", "E", "+", "-", ".", "_", "x", "1/", "siemens", "dB", "Np")


def units_case(rng: random.Random) -> tuple[str, str]:
    """A unit string, for a parameter's declaration and for `--set`'s value."""
    return "".join(rng.choice(_UNIT_TOKENS) for _ in range(rng.randint(1, 8))), rng.choice(("1", "1e308", "-3",
                                                                                             "4.9e-324", "1/3"))


def run_units_case(unit: str, number: str) -> Outcome:
    """The unit in a model (a positioned P7xx, or a model) and on `--set` (a P502): pogc's words either way."""
    import pogc

    start = time.monotonic()
    text = ("model m\n" f"param R: positive = 2 [{unit}]\n" "block i: dynamic(1, R, state = through)\n"
            "chain { 0 -> (1) i (2) <- 0 }\n")
    verdict = "ok"
    for overrides in ({}, {"R": f"{number} {unit}"}):
        try:
            pogc.compile_source(text, FILE, overrides, units="check")
        except pogc.PogError as error:
            verdict = "error"
            problem = _positioned(error, text) if not overrides else ""
            words = next((d.message for d in error.diagnostics if _PYTHON_WORDS.search(d.message)), "")
            if problem or words:
                return Outcome("crash", time.monotonic() - start, problem or f"Python's words: {words}")
        except Exception:  # noqa: BLE001
            return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    return Outcome(verdict, time.monotonic() - start)


# ---- damaged run cards -------------------------------------------------------------------------------

def cards_case(rng: random.Random) -> list[tuple[str, object]]:
    """Damage to a run card's JSON: each a (path of keys, what happens there) pair."""
    edits = []
    for _ in range(rng.randint(1, 3)):
        where = rng.choice(("header", "digest", "body.kernel.columns", "body.kernel.n_z", "body.kernel.n_energy",
                            "body.kernel.params", "body.kernel.inputs", "body.kernel.name", "body.library",
                            "body.names", "body.bounds", "body.files", "body.kernel.units", "bytes"))
        what = rng.choice(("drop", "pop", "reverse", 0, -1, 10 ** 9, "x", None, [], {}, 1.5, "flip"))
        edits.append((where, what))
    return edits


def _damage(text: str, edits: list[tuple[str, object]], rng: random.Random, remake_digest: bool) -> str:
    from pogc.running import runcard

    try:
        card = json.loads(text)
    except ValueError:
        return text
    for where, what in edits:
        if where == "bytes":
            data = bytearray(json.dumps(card).encode())
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            return data.decode("utf-8", "replace")
        *path, last = where.split(".")
        node = card
        for key in path:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict) or last not in node:
            continue
        if what == "drop":
            del node[last]
        elif what in ("pop", "reverse") and isinstance(node[last], list) and node[last]:
            node[last].pop() if what == "pop" else node[last].reverse()
        elif what != "flip":
            node[last] = what
    if remake_digest and isinstance(card.get("body"), dict):
        card["digest"] = runcard._digest(card["body"])
    return json.dumps(card)


_CARD: list[tuple[Path, object, str]] = []  # the worker's card, made once: its path, the args, its text


def run_cards_case(edits: list[tuple[str, object]], seed: int = 0) -> Outcome:
    """The damaged card must be a miss, or the very kernel the whole card gave (or, when its digest was
    remade to match, a kernel whose sizes and names are its library's): never an exception."""
    from pogc.running import runcard

    start = time.monotonic()
    before = os.environ.get("POGC_CACHE_DIR")
    try:
        path, args, text = _card()
    except Exception:  # noqa: BLE001 - no C compiler here: nothing to damage
        return Outcome("ok", time.monotonic() - start)
    rng = random.Random(seed)
    try:
        os.environ["POGC_CACHE_DIR"] = str(path.parent.parent)
        whole = runcard.find(args)
        remade = rng.random() < 0.5
        path.write_text(_damage(text, edits, rng, remake_digest=remade))
        found = runcard.find(args)
        # a card whose digest was remade to match its damage is checked against its library: the sizes and
        # names a run's buffers are made from must be the library's (its units and bounds only its digest holds)
        trusted_wrongly = found is not None and found != whole and (not remade or not runcard._as_built(found[0]))
    except Exception:  # noqa: BLE001
        return Outcome("crash", time.monotonic() - start, traceback.format_exc())
    finally:
        path.write_text(text)
        _restore("POGC_CACHE_DIR", before)
    if whole is None:
        return Outcome("crash", time.monotonic() - start, "the whole card was a miss")
    if trusted_wrongly:
        return Outcome("crash", time.monotonic() - start, f"a damaged card was trusted: {edits}")
    return Outcome("error" if found is None else "ok", time.monotonic() - start)  # "error": a miss, run cold


def _card() -> tuple[Path, object, str]:
    """This worker's run card of `pogc simulate models/rlc.pog` (a cold run, once), in a private cache of its own."""
    if not _CARD:
        import tempfile

        from pogc.front.cli import main
        from pogc.front.commands.options import Parser, simulate_parser

        cache = Path(tempfile.mkdtemp(prefix="pogc-fuzz-cache-"))
        before = os.environ.get("POGC_CACHE_DIR")
        os.environ["POGC_CACHE_DIR"] = str(cache)
        argv = ["simulate", str(ROOT / "models" / "rlc.pog"), "--target", "c", "--t-end", "0.001", "--dt", "1e-4",
                "--csv", str(cache / "out.csv")]
        try:
            # the run's summary is not the fuzz worker's (its standard output is one JSON line per case)
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                status = main(argv)
            if status != 0:
                raise RuntimeError("the cold run failed")
        finally:
            _restore("POGC_CACHE_DIR", before)
        (path,) = (cache / "cards").iterdir()
        _CARD.append((path, simulate_parser(Parser).parse_args(argv), path.read_text()))
    return _CARD[0]


def _restore(name: str, value: str | None) -> None:
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value
