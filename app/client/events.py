"""Reading a server-sent event stream (a job's ``/events``) into (event, data) pairs.

Kept apart from the clients because it is pure text handling, with a sync
and an async form that share one parser.
"""

from __future__ import annotations

from typing import AsyncIterator, Iterator


def _sse(lines: Iterator[str]) -> Iterator[tuple[str, str]]:
    """(event, data) pairs of a server-sent event stream, given its lines."""
    event, data = "message", []
    for line in lines:
        if line == "":
            if data:
                yield event, "\n".join(data)
            event, data = "message", []
        elif line.startswith(":"):
            continue
        else:
            key, _, value = line.partition(":")
            value = value[1:] if value.startswith(" ") else value
            if key == "event":
                event = value
            elif key == "data":
                data.append(value)


async def _asse(lines: AsyncIterator[str]) -> AsyncIterator[tuple[str, str]]:
    buffer: list[str] = []
    async for line in lines:
        buffer.append(line)
        if line == "":
            for pair in _sse(iter(buffer)):
                yield pair
            buffer = []
    if buffer:
        for pair in _sse(iter([*buffer, ""])):
            yield pair
