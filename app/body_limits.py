"""Request body limits, enforced before anything parses the body.

:class:`BodyLimitMiddleware` answers 413 when ``Content-Length`` (or the
bytes actually received, for a chunked body) exceeds ``max_body_bytes``,
without reading further; and 400 when a JSON body nests deeper than
``max_json_depth`` (counted on the raw bytes, brackets inside strings
excluded), so no parser recursion or huge allocation happens; and 408
when the body takes longer than ``timeout_s`` to arrive (a slow client
holding a connection open).
"""

from __future__ import annotations

import asyncio

import numpy as np
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.errors import refuse

__all__ = ["BodyLimitMiddleware", "json_depth"]

_OPEN = (ord("["), ord("{"))
_CLOSE = (ord("]"), ord("}"))


def json_depth(body: bytes, *, at_most: int | None = None) -> int:
    """Deepest nesting of arrays and objects in a JSON text.

    Brackets inside strings do not count (a quote preceded by an odd number
    of backslashes is escaped). Linear time, vectorised.

    Parameters
    ----------
    body : bytes
    at_most : int, optional
        If the body has no more than this many opening brackets, return
        their count at once (an upper bound of the depth): the common case.

    Examples
    --------
    >>> json_depth(b'{"a": [1, [2]], "b": "[[[["}')
    3
    """
    opens = body.count(b"[") + body.count(b"{")
    if at_most is not None and opens <= at_most:
        return opens
    if opens == 0:
        return 0
    b = np.frombuffer(body, dtype=np.uint8)
    quote = b == ord('"')
    backslash = b == ord("\\")
    if quote.any() and backslash.any():
        idx = np.arange(b.size)
        last_plain = np.maximum.accumulate(np.where(backslash, -1, idx))
        run_before = np.zeros(b.size, dtype=np.int64)  # backslashes right before each byte
        run_before[1:] = idx[:-1] - last_plain[:-1]
        quote &= run_before % 2 == 0
    inside = (np.cumsum(quote, dtype=np.int64) % 2).astype(bool)
    step = np.zeros(b.size, dtype=np.int32)
    step[np.isin(b, _OPEN)] = 1
    step[np.isin(b, _CLOSE)] = -1
    step[inside] = 0
    return int(np.cumsum(step, dtype=np.int64).max(initial=0))


def _is_json(content_type: str | None) -> bool:
    if content_type is None:
        return True  # FastAPI parses a body without a content type as JSON
    main = content_type.split(";", 1)[0].strip().lower()
    return main == "application/json" or main.endswith("+json")


class BodyLimitMiddleware:
    """ASGI middleware: bounded request bodies, bounded JSON nesting.

    Parameters
    ----------
    app : ASGI application
    max_bytes : int
        Largest body; beyond it 413 before reading on.
    max_depth : int
        Deepest JSON nesting; beyond it 400.
    timeout_s : float, optional
        Longest time the whole body may take to arrive; beyond it 408.
    """

    def __init__(
        self, app: ASGIApp, *, max_bytes: int, max_depth: int, timeout_s: float | None = None
    ) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.max_depth = max_depth
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Read the body within the limits, then hand it to the app."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        declared = headers.get("content-length")
        if declared is not None:
            if not declared.strip().isdigit():
                await self._refuse(scope, receive, send, 400, "Content-Length is not an integer")
                return
            if int(declared) > self.max_bytes:
                await self._too_large(scope, receive, send, int(declared))
                return
        try:
            # one timeout for the whole body (asyncio.timeout: no task per message, unlike
            # wait_for); the answers to a refused body are sent outside it
            async with asyncio.timeout(self.timeout_s):
                chunks = await self._read(receive)
        except TimeoutError:
            await self._refuse(
                scope,
                receive,
                send,
                408,
                f"not received within {self.timeout_s:g} s (setting body_timeout_s)",
                code="body_timeout",
                headers={"Connection": "close"},
            )
            return
        if chunks is None:
            return  # the client left; nothing to answer
        if isinstance(chunks, int):
            await self._too_large(scope, receive, send, None)
            return
        body = b"".join(chunks)
        if body and _is_json(headers.get("content-type")):
            depth = json_depth(body, at_most=self.max_depth)
            if depth > self.max_depth:
                await self._refuse(
                    scope,
                    receive,
                    send,
                    400,
                    f"JSON nested {depth} levels deep, more than the limit {self.max_depth} "
                    "(setting max_json_depth)",
                    code="json_too_deep",
                )
                return

        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(
        self, scope: Scope, receive: Receive, send: Send, declared: int | None
    ) -> None:
        size = "" if declared is None else f"{declared} bytes is "
        await self._refuse(
            scope,
            receive,
            send,
            413,
            f"{size}more than the limit {self.max_bytes} bytes (setting max_body_bytes)",
            headers={"Connection": "close"},
        )

    async def _read(self, receive: Receive) -> list[bytes] | int | None:
        """The body's chunks; None if the client left, the size so far beyond ``max_bytes``."""
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return None
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                return size
            chunks.append(chunk)
            if not message.get("more_body", False):
                return chunks

    @staticmethod
    async def _refuse(
        scope: Scope,
        receive: Receive,
        send: Send,
        status: int,
        msg: str,
        *,
        code: str | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        details = [{"loc": ["body"], "msg": msg, "type": code or "body_limit"}]
        await refuse(
            scope,
            receive,
            send,
            status,
            f"request body: {msg}",
            code=code,
            details=details,
            headers=headers,
        )
